//! `nmpc certify point-stabilization`: Theorem 3.1 for the holonomic robot.

use std::cmp::Ordering;

use clap::Args;
use nmpc_certify::discrete::GrowthSequence;
use nmpc_certify::exact::to_f64;
use nmpc_certify::FigureValue;
use nmpc_models::point_stabilization::certificate::{
    check_weights, MecanumRobot, PointStabilization, PointStabilizationCertificate, PositionBox,
};

use super::{
    bad_parameter, comparison_table, decimal, new_report, number, param, shown, text, Comparison,
    Decimal, OutputArgs,
};
use crate::error::{CliError, CliResult};
use crate::report::{Report, Section, Table};

/// Parameters of Theorem 3.1 (defaults: the thesis' §3.5 set-up).
#[derive(Debug, Args)]
pub struct PointStabilizationArgs {
    /// Weight ratio λ of assumption (3.6), read exactly (decimal or fraction).
    #[arg(long, default_value = "0.05", value_parser = decimal)]
    pub lambda: Decimal,
    /// Sampling time τ in seconds, read exactly.
    #[arg(long, default_value = "0.025", value_parser = decimal)]
    pub tau: Decimal,
    /// Wheel radius r (m) of the mecanum robot (2.46).
    #[arg(long, default_value_t = MecanumRobot::SUMMIT_XL_STEEL.wheel_radius)]
    pub wheel_radius: f64,
    /// Wheel-speed limit ū_w (rad/s) of (3.1).
    #[arg(long, default_value_t = MecanumRobot::SUMMIT_XL_STEEL.max_wheel_speed)]
    pub max_wheel_speed: f64,
    /// Half wheel-base length a (m).
    #[arg(long, default_value_t = MecanumRobot::SUMMIT_XL_STEEL.half_length)]
    pub half_length: f64,
    /// Half wheel-base width b (m).
    #[arg(long, default_value_t = MecanumRobot::SUMMIT_XL_STEEL.half_width)]
    pub half_width: f64,
    /// Position bound x̄₁ (m) of X = [−x̄₁, x̄₁] × [−x̄₂, x̄₂] × [−π, π].
    #[arg(long, default_value_t = 2.0)]
    pub x1_bar: f64,
    /// Position bound x̄₂ (m).
    #[arg(long, default_value_t = 2.0)]
    pub x2_bar: f64,
    /// Ignore the wheel-speed limit: only α₂ > 0 constrains the maneuver length k_m.
    #[arg(long)]
    pub no_wheel_limit: bool,
    /// Maneuver length k_m for the γ_k and α_N tables (default: the certified best k_m).
    #[arg(long)]
    pub k_m: Option<u64>,
    /// Largest horizon N (and index k) of the γ_k and α_N tables.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(2..=10_000))]
    pub n_max: u64,
    /// Diagonal weights q₁,q₂,q₃,r₁,r₂,r₃ of the running cost (3.2) to check assumption
    /// (3.6) for, read exactly.
    #[arg(long, value_delimiter = ',', value_name = "Q1,Q2,Q3,R1,R2,R3", value_parser = decimal)]
    pub weights: Option<Vec<Decimal>>,
    /// Also estimate γ̂_k = sup V_k/ℓ* (k ≤ n-max) from this many Halton samples of X with
    /// nmpc's solver on the thesis model, and print it beside the proven γ_k (the
    /// weights of --weights, else the largest R that (3.6) allows for Q = diag(1, 1, 2)).
    /// An estimate, not a proof; off by default, so the certificate's figures stay as
    /// they are.
    #[arg(long, value_name = "SAMPLES")]
    pub estimate: Option<usize>,
    /// Output format.
    #[command(flatten)]
    pub output: OutputArgs,
}

impl PointStabilizationArgs {
    /// Whether every certificate parameter is the thesis' (the comparison is shown then).
    fn is_thesis(&self) -> bool {
        let robot = MecanumRobot::SUMMIT_XL_STEEL;
        self.lambda.text == "0.05"
            && self.tau.text == "0.025"
            && self.wheel_radius == robot.wheel_radius
            && self.max_wheel_speed == robot.max_wheel_speed
            && self.half_length == robot.half_length
            && self.half_width == robot.half_width
            && self.x1_bar == 2.0
            && self.x2_bar == 2.0
            && !self.no_wheel_limit
    }
}

/// Computes the certificate and lays it out.
pub fn report(a: &PointStabilizationArgs) -> CliResult<Report> {
    let params = PointStabilization::new(a.lambda.value.clone(), a.tau.value.clone())
        .map_err(bad_parameter)?;
    let robot = MecanumRobot {
        wheel_radius: a.wheel_radius,
        max_wheel_speed: a.max_wheel_speed,
        half_length: a.half_length,
        half_width: a.half_width,
    };
    let bounds = PositionBox {
        x1_bar: a.x1_bar,
        x2_bar: a.x2_bar,
    };
    let limits = (!a.no_wheel_limit).then_some((&robot, &bounds));
    let cert = PointStabilizationCertificate::compute(&params, limits).map_err(bad_parameter)?;
    let figures = cert.figures();

    let mut r = new_report(
        "point-stabilization",
        "Point stabilisation of the holonomic robot (thesis ch. 3, Theorem 3.1)",
    );
    r.parameters = vec![
        param("λ", text(&a.lambda.text)),
        param("τ [s]", text(&a.tau.text)),
    ];
    if a.no_wheel_limit {
        r.parameters
            .push(param("wheel-speed limit", text("ignored")));
    } else {
        r.parameters.extend([
            param("r [m]", number(a.wheel_radius)),
            param("ū_w [rad/s]", number(a.max_wheel_speed)),
            param("a [m]", number(a.half_length)),
            param("b [m]", number(a.half_width)),
            param(
                "X",
                text(format!(
                    "[−{0}, {0}] × [−{1}, {1}] × [−π, π]",
                    a.x1_bar, a.x2_bar
                )),
            ),
        ]);
    }

    let mut main = Section::new("certificate", "Certificate (Theorem 3.1, N = 2)");
    main.figures = figures.clone();
    main.notes.push(format!(
        "N = 2 is {} for these parameters: α₂ = {} at k_m = {}.",
        if cert.stabilizing() {
            "certified stabilising"
        } else {
            "NOT certified stabilising"
        },
        FigureValue::Exact(cert.best_alpha_2.clone()),
        cert.best_k_m
    ));
    r.sections.push(main);

    let k_m = a.k_m.unwrap_or(cert.best_k_m);
    let seq = params.growth_sequence(k_m).map_err(bad_parameter)?;
    r.sections
        .push(sequence_section(&seq, k_m, a.n_max as usize)?);

    if let Some(w) = &a.weights {
        if w.len() != 6 {
            return Err(CliError::usage(format!(
                "--weights needs 6 values q1,q2,q3,r1,r2,r3, got {}",
                w.len()
            )));
        }
        let q = [w[0].value.clone(), w[1].value.clone(), w[2].value.clone()];
        let rr = [w[3].value.clone(), w[4].value.clone(), w[5].value.clone()];
        let check = check_weights(&q, &rr, &a.lambda.value).map_err(bad_parameter)?;
        let mut s = Section::new("weights", "Assumption (3.6) for the given weights");
        let mut t = Table::new("conditions", "Conditions", &["condition", "holds"]);
        for (name, ok) in &check.conditions {
            t.push(vec![text(*name), FigureValue::Bool(*ok)]);
        }
        s.tables.push(t);
        if let Some(l) = &check.smallest_lambda {
            s.notes.push(format!(
                "The smallest λ for which these weights satisfy (3.6) is {}.",
                FigureValue::Exact(l.clone())
            ));
        }
        r.sections.push(s);
    }

    if let Some(samples) = a.estimate {
        r.sections.push(estimate_section(a, &seq, k_m, samples)?);
    }

    if a.is_thesis() {
        let mut s = Section::new("thesis", "Comparison with the thesis");
        s.tables.push(comparison_table(vec![
            Comparison {
                figure: "k_m* (3.17)",
                thesis: "81",
                ours: shown(&figures, "k_m_star"),
                agrees: cert.k_m_star == 81,
                note: "",
            },
            Comparison {
                figure: "least stabilising k_m",
                thesis: "81 (§3.5.1)",
                ours: shown(&figures, "min_stabilizing_k_m"),
                agrees: cert.min_stabilizing_k_m == 81,
                note: "exact condition k_m > λ/τ² + 1/2 = 80.5",
            },
            Comparison {
                figure: "ᾱ₂ (3.18)",
                thesis: "0.012384",
                ours: shown(&figures, "alpha_2_bar"),
                agrees: (to_f64(&cert.alpha_2_bar) - 0.012384).abs() < 5e-7,
                note: "",
            },
            Comparison {
                figure: "t̄_m (3.8)",
                thesis: "≈ 3.5 s",
                ours: shown(&figures, "t_bar_m"),
                agrees: cert
                    .maneuver_time
                    .is_some_and(|m| (m.t_bar_m - 3.5).abs() < 0.05),
                note: "line search = closed form (√(2(x̄₁²+x̄₂²)) + π(a+b))/(r ū_w)",
            },
        ]));
        s.notes.push(
            "(3.17) is stated as k_m > k_m* with k_m* = ⌈λ/τ² + 1/2⌉; the exact condition \
             α₂ > 0 ⟺ k_m > λ/τ² + 1/2 makes k_m = 81 = k_m* already stabilising \
             (γ₂ = 13121/6561 < 2), which is how §3.5.1 uses it."
                .to_string(),
        );
        s.notes.push(
            "The inverse of R_e printed in (3.9) is the transpose of the true inverse; the \
             maneuver controls use the true one (no figure changes: only rotation-invariant \
             norms enter the bounds)."
                .to_string(),
        );
        r.sections.push(s);
    }
    Ok(r)
}

/// The estimated γ̂_k on the thesis model beside the proven γ_k of `seq`.
fn estimate_section(
    a: &PointStabilizationArgs,
    seq: &GrowthSequence,
    k_m: u64,
    samples: usize,
) -> CliResult<Section> {
    use nmpc_certify::estimate::{estimate, EstimatorSettings, Sampling, StateBox};
    use nmpc_models::point_stabilization::{Setup, Weights};
    if a.no_wheel_limit || a.x1_bar != a.x2_bar {
        return Err(CliError::usage(
            "--estimate solves the thesis OCP: it needs the wheel-speed limit and x̄₁ = x̄₂",
        ));
    }
    let lambda = a.lambda.to_f64();
    let weights = match &a.weights {
        Some(w) if w.len() == 6 => Weights {
            q: [w[0].to_f64(), w[1].to_f64(), w[2].to_f64()],
            r: [w[3].to_f64(), w[4].to_f64(), w[5].to_f64()],
        },
        _ => Weights::assumption_3_6(1.0, 2.0, lambda),
    };
    let setup = Setup {
        horizon: 2,
        tau: a.tau.to_f64(),
        weights,
        lambda,
        wheel_limit: a.max_wheel_speed,
        position_bound: a.x1_bar,
    };
    setup.validate().map_err(|e| CliError::usage(e.0))?;
    let pi = std::f64::consts::PI;
    let set = StateBox::new(
        vec![-a.x1_bar, -a.x2_bar, -pi],
        vec![a.x1_bar, a.x2_bar, pi],
    )
    .map_err(bad_parameter)?;
    let settings = EstimatorSettings {
        max_horizon: a.n_max as usize,
        sampling: Sampling::Halton { samples },
        ..EstimatorSettings::default()
    };
    let problem = |k| {
        Setup {
            horizon: k,
            ..setup
        }
        .ocp()
    };
    let est = estimate::<_, nmpc_runtime::RiccatiQp>(problem, &set, &settings, Default::default())
        .map_err(|e| CliError::failure(format!("the estimate failed: {e}")))?;
    let mut s = Section::new(
        "estimate",
        &format!("Estimated growth bounds from {samples} samples (an estimate, not a proof)"),
    );
    let mut t = Table::new(
        "gamma_estimate",
        &format!("γ̂_k = sup V_k/ℓ* beside the proven γ_k (3.12) at k_m = {k_m}"),
        &[
            "k",
            "γ̂_k (estimate)",
            "γ_k (3.12)",
            "γ_k − γ̂_k",
            "failed solves",
        ],
    );
    for (k, g) in est.gamma.iter().enumerate() {
        let proven = to_f64(&seq.gamma(k + 1).map_err(bad_parameter)?);
        t.push(vec![
            FigureValue::Integer(k as u64 + 1),
            FigureValue::Real(*g),
            FigureValue::Real(proven),
            FigureValue::Real(proven - g),
            FigureValue::Integer(est.horizons[k].failed_samples() as u64),
        ]);
    }
    s.tables.push(t);
    s.figures = est.figures();
    s.notes.push(format!(
        "Weights Q = diag{:?}, R = diag{:?}; (3.6) with λ = {} is {}.",
        weights.q,
        weights.r,
        a.lambda.text,
        if setup
            .weights
            .check_assumption_3_6(lambda)
            .map(|c| c.holds)
            .unwrap_or(false)
        {
            "satisfied: every γ̂_k must lie below γ_k"
        } else {
            "violated: the proven γ_k need not bound these weights' V_k"
        }
    ));
    s.notes.push(super::model::DISCLAIMER.to_string());
    Ok(s)
}

/// γ_k and α_N tables for a growth sequence, k, N = 1..=n_max (α from N = 2).
pub(crate) fn sequence_section(seq: &GrowthSequence, k_m: u64, n_max: usize) -> CliResult<Section> {
    let mut s = Section::new(
        "sequences",
        &format!("Growth bound and performance index at k_m = {k_m}"),
    );
    let mut gamma = Table::new("gamma", "γ_k (3.12)", &["k", "γ_k"]);
    for k in 1..=n_max {
        let g = seq.gamma(k).map_err(bad_parameter)?;
        gamma.push(vec![FigureValue::Integer(k as u64), FigureValue::Exact(g)]);
    }
    s.tables.push(gamma);
    s.tables.push(alpha_table(seq, n_max)?);
    Ok(s)
}

/// α_N of (2.36) for N = 2..=n_max: exact sign and rounded value.
pub(crate) fn alpha_table(seq: &GrowthSequence, n_max: usize) -> CliResult<Table> {
    let mut alpha = Table::new(
        "alpha",
        "α_N (2.36), sign exact",
        &["N", "α_N ≈", "sign", "stabilising"],
    );
    for e in seq.alpha_table(n_max).map_err(bad_parameter)? {
        let sign = match e.sign {
            Ordering::Greater => "> 0",
            Ordering::Equal => "= 0 exactly",
            Ordering::Less => "< 0",
        };
        alpha.push(vec![
            FigureValue::Integer(e.horizon as u64),
            FigureValue::Real(e.approx),
            text(sign),
            FigureValue::Bool(e.sign == Ordering::Greater),
        ]);
    }
    if alpha.rows.is_empty() {
        return Err(CliError::usage("--n-max must be at least 2"));
    }
    Ok(alpha)
}
