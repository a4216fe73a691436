//! `nmpc certify`: the binary's JSON and text output against figures derived by hand from
//! the thesis' formulas (and the thesis' printed values where they agree), and its exit
//! codes for bad input.

use std::process::{Command, Output};

use serde_json::Value;

fn nmpc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_nmpc"))
        .args(args)
        .output()
        .expect("the nmpc binary runs")
}

fn json(args: &[&str]) -> Value {
    let out = nmpc(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("valid JSON")
}

/// The value of figure `key` in section `section`.
fn figure<'a>(report: &'a Value, section: &str, key: &str) -> &'a Value {
    report["sections"][section]["figures"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["key"] == key)
        .unwrap_or_else(|| panic!("no figure {key} in {section}"))
        .get("value")
        .unwrap()
}

#[test]
fn point_stabilisation_figures_of_theorem_3_1() {
    let r = json(&["certify", "point-stabilization", "--json"]);
    // By hand: λ/τ² = 0.05/0.025² = 80, k_m* = ⌈80.5⌉ = 81, ᾱ₂ = (80 + 1/4)/(80 + 1/2)²
    // = 321/25921, attained at k_m = 2·80 + 1 = 161.
    assert_eq!(figure(&r, "certificate", "weight_ratio")["exact"], "80");
    assert_eq!(figure(&r, "certificate", "k_m_star"), 81);
    assert_eq!(
        figure(&r, "certificate", "alpha_2_bar")["exact"],
        "321/25921"
    );
    assert_eq!(figure(&r, "certificate", "best_k_m"), 161);
    // t̄_m = (√(2·8) + π·0.428)/(0.127·12) by the closed form of (3.8).
    let t = figure(&r, "certificate", "t_bar_m");
    let closed = (4.0 + std::f64::consts::PI * 0.428) / (0.127 * 12.0);
    let (v, e) = (t["value"].as_f64().unwrap(), t["error"].as_f64().unwrap());
    assert!(
        v <= closed + 1e-12 && closed <= v + e + 1e-12,
        "{v} ± {e} vs {closed}"
    );
    // γ₂ at k_m = 161 by (3.16): (2·161² − 2·161 + 161)/161² = 321/161, and α₂ = ᾱ₂.
    let gamma = r["sections"]["sequences"]["gamma"].as_array().unwrap();
    assert_eq!(gamma[1]["k"], 2);
    assert_eq!(gamma[1]["γ_k"]["exact"], "321/161");
    let alpha = r["sections"]["sequences"]["alpha"].as_array().unwrap();
    assert_eq!(alpha[0]["N"], 2);
    assert!((alpha[0]["α_N ≈"].as_f64().unwrap() - 321.0 / 25921.0).abs() < 1e-15);
    assert_eq!(alpha.len(), 9, "N = 2..=10 by default");
    assert!(r["sections"]["thesis"]["thesis_comparison"].is_array());
}

#[test]
fn point_stabilisation_at_an_integer_tie_is_not_stabilising() {
    // λ/τ² + 1/2 = 0.795/0.01 + 1/2 = 80 exactly: k_m = 80 gives γ₂ = 2 and α₂ = 0, which
    // must be reported as "= 0 exactly", not as rounding noise; no thesis comparison.
    let r = json(&[
        "certify",
        "point-stabilization",
        "--lambda",
        "0.795",
        "--tau",
        "0.1",
        "--no-wheel-limit",
        "--k-m",
        "80",
        "--json",
    ]);
    assert_eq!(figure(&r, "certificate", "k_m_star"), 80);
    assert_eq!(figure(&r, "certificate", "min_stabilizing_k_m"), 81);
    let alpha = r["sections"]["sequences"]["alpha"].as_array().unwrap();
    assert_eq!(alpha[0]["sign"], "= 0 exactly");
    assert_eq!(alpha[0]["stabilising"], false);
    assert!(r["sections"].get("thesis").is_none());
}

#[test]
fn path_following_minimal_horizons_differ_from_the_thesis_by_one() {
    for (path, n_hat) in [("sinusoid", 29), ("square", 36)] {
        let r = json(&["certify", "path-following", "--path", path, "--json"]);
        assert_eq!(figure(&r, "certificate", "N_hat"), n_hat, "{path}");
        assert_eq!(
            figure(&r, "certificate", "alpha_N_hat_minus_1")["exact"],
            "0"
        );
        // γ_i = i up to k_m + 1, so α_N = 0 exactly for every N ≤ k_m + 1 = N̂ − 1.
        let alpha = r["sections"]["sequences"]["alpha"].as_array().unwrap();
        for row in alpha {
            let n = row["N"].as_u64().unwrap();
            let expect = if n < n_hat { "= 0 exactly" } else { "> 0" };
            assert_eq!(row["sign"], expect, "{path}, N = {n}");
        }
        let text =
            String::from_utf8(nmpc(&["certify", "path-following", "--path", path]).stdout).unwrap();
        assert!(text.contains(&format!("α_N > 0 for all N ≥ {}", n_hat - 1)));
    }
}

#[test]
fn path_following_maneuver_lengths_per_reading() {
    let r = json(&["certify", "path-following", "--json"]);
    let rows = r["sections"]["maneuver_lengths"]["readings"]
        .as_array()
        .unwrap();
    // Sinusoid, X = [−8, 2] × [−2, 2], ū = 2, τ = 0.2: diameter √116 → ⌈10.77/0.4⌉ = 27;
    // k_rot = ⌈π/0.4⌉ = 8; v̄ = 2/5 (u_ref = v(1, 5cos(θ/2), 0)) → k_n = ⌈187.5⌉ = 188.
    let diameter = rows
        .iter()
        .find(|r| r["reading"] == "diameter of X")
        .unwrap();
    assert_eq!(diameter["k_m"], 27);
    assert_eq!(diameter["k_m,rot"], 8);
    assert_eq!(diameter["k_n"], 188);
    assert!((diameter["v̄"].as_f64().unwrap() - 0.4).abs() < 1e-12);
    // --from-sets uses them for the growth bound.
    let r = json(&[
        "certify",
        "path-following",
        "--from-sets",
        "diameter",
        "--json",
    ]);
    assert_eq!(figure(&r, "certificate", "k_m"), 27);
    assert_eq!(figure(&r, "certificate", "k_n"), 188);
    assert_eq!(figure(&r, "certificate", "N_hat"), 29);
}

#[test]
fn acceleration_maneuver_times_and_horizon() {
    let r = json(&["certify", "acceleration", "--json"]);
    // (4.15) for x̄ = v̄ = ā = 1: t_k = 2, t_m = 0.5, t_n = 1 (the thesis' values).
    assert_eq!(figure(&r, "certificate", "t_k"), 2.0);
    assert_eq!(figure(&r, "certificate", "t_m"), 0.5);
    assert_eq!(figure(&r, "certificate", "t_n"), 1.0);
    assert_eq!(figure(&r, "certificate", "psi"), 0.5);
    // T̂ is where α_{T,δ} changes sign: α at the requested horizons must agree with it.
    let t_hat = figure(&r, "certificate", "t_hat")["value"]
        .as_f64()
        .unwrap();
    for row in r["sections"]["alpha"]["alpha"].as_array().unwrap() {
        let t: f64 = row["T [s]"].as_str().unwrap().parse().unwrap();
        let alpha = row["α_{T,δ}"].as_f64().unwrap();
        assert_eq!(alpha > 0.0, t > t_hat, "T = {t}: α = {alpha}, T̂ = {t_hat}");
    }
    let readings = r["sections"]["readings"]["t_hat"].as_array().unwrap();
    assert_eq!(readings.len(), 3);
    let valid: Vec<_> = readings
        .iter()
        .filter(|r| r["valid bound"] == true)
        .collect();
    assert_eq!(valid.len(), 1);
    assert_eq!(valid[0]["T̂ [s]"]["value"].as_f64().unwrap(), t_hat);
}

#[test]
fn every_subcommand_has_help() {
    for sub in ["point-stabilization", "path-following", "acceleration"] {
        let out = nmpc(&["certify", sub, "--help"]);
        assert!(out.status.success());
        let help = String::from_utf8(out.stdout).unwrap();
        assert!(help.contains("--json"), "{sub}");
    }
    let out = nmpc(&["certify", "--help"]);
    assert!(String::from_utf8(out.stdout)
        .unwrap()
        .contains("path-following"));
}

#[test]
fn bad_parameters_are_usage_errors() {
    for args in [
        &["certify", "point-stabilization", "--tau", "0"][..],
        &["certify", "point-stabilization", "--tau", "fast"],
        &["certify", "point-stabilization", "--weights", "1,1,1"],
        &["certify", "path-following", "--k-m", "1"],
        &["certify", "path-following", "--x1", "1,2,3"],
        &["certify", "acceleration", "--delta", "-1"],
        &["certify", "acceleration", "--horizons", "0.05"],
        &["certify", "nonsense"],
    ] {
        let out = nmpc(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(!out.stderr.is_empty(), "{args:?} explains itself");
        assert!(out.stdout.is_empty(), "{args:?} prints no result");
    }
}

/// A controller configuration of the holonomic model with weights satisfying (3.6) for
/// λ = 0.05 (r₁ = r₂ = λq₁/2, r₃ = λq₃) on X = [−2, 2]² × [−π, π].
const HOLONOMIC_3_6: &str = r#"
horizon = 2
params = [0.025, 1.0, 1.0, 2.0, 0.025, 0.025, 0.1]
qp = "riccati"

[bounds]
state_lower = [-2.0, -2.0, -3.141592653589793]
state_upper = [2.0, 2.0, 3.141592653589793]
path_lower = [-12.0, -12.0, -12.0, -12.0]
path_upper = [12.0, 12.0, 12.0, 12.0]
"#;

/// The CSTR of the problem zoo on its operating box X = [0.4, 0.6] × [345, 355] (the
/// coolant bounds of `zoo::cstr`, 0.1 min intervals).
const CSTR_BOX: &str = r#"
dt = 0.1
qp = "riccati"

[bounds]
state_lower = [0.4, 345.0]
state_upper = [0.6, 355.0]
control_lower = [280.0]
control_upper = [370.0]
"#;

fn holonomic_model() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../models/src/point_stabilization/holonomic_model.rs")
}

#[test]
fn certify_model_refuses_a_configuration_without_finite_state_bounds() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("certify-model-bad");
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("unbounded.toml");
    std::fs::write(
        &config,
        "horizon = 2\n[bounds]\nstate_lower = [-2.0, -2.0, -4.0]\n",
    )
    .unwrap();
    let model = holonomic_model();
    let out = nmpc(&[
        "certify",
        "model",
        "--model",
        model.to_str().unwrap(),
        "--config",
        config.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("state_upper must be given"), "{err}");
    let out = nmpc(&[
        "certify",
        "model",
        "--model",
        model.to_str().unwrap(),
        "--config",
        config.to_str().unwrap(),
        "--max-horizon",
        "0",
    ]);
    assert!(!out.status.success());
}

/// Builds the exported holonomic model's estimator in release mode (minutes on a shared
/// machine) and checks its JSON against the analytic growth bounds of (3.12).
#[test]
#[ignore = "builds an exported crate in release mode (several minutes)"]
fn certify_model_estimate_of_the_holonomic_robot_lies_below_the_analytic_bound() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("certify-model");
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("holonomic.toml");
    std::fs::write(&config, HOLONOMIC_3_6).unwrap();
    let model = holonomic_model();
    let work = dir.join("work");
    let svg = dir.join("svg");
    let r = json(&[
        "certify",
        "model",
        "--model",
        model.to_str().unwrap(),
        "--config",
        config.to_str().unwrap(),
        "--samples",
        "100",
        "--max-horizon",
        "4",
        "--work-dir",
        work.to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
        "--json",
    ]);
    assert!(svg.join("gamma.svg").is_file());
    assert!(svg.join("value_functions.svg").is_file());
    // A horizon the estimate calls stabilising decreases V_N along the closed loops from
    // the sampled states (checked by the generated program against (2.37)).
    let loops = &r["closed_loops"];
    assert_eq!(loops["horizon"], 2);
    assert_eq!(loops["failed_solves"], 0, "{loops}");
    assert_eq!(loops["decreasing"], loops["loops"], "{loops}");
    assert_eq!(loops["satisfied"], loops["loops"], "{loops}");
    assert_eq!(r["samples"], 100);
    assert_eq!(r["shortest_horizon"], 2);
    assert!(r["note"].as_str().unwrap().contains("not a proof"));
    // γ_k of (3.12) with λ/τ² = 80 and the certified k_m = 161.
    let (w, km) = (80.0, 161.0);
    let gamma: Vec<f64> = r["gamma"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g.as_f64().unwrap())
        .collect();
    for (i, g) in gamma.iter().enumerate() {
        let k = (i + 1) as f64;
        let analytic =
            (k.powi(3) / 3.0 - (km + 0.5) * k * k + (km * km + km + w + 1.0 / 6.0) * k) / (km * km);
        assert!(*g <= analytic + 1e-9, "γ̂_{} = {g} > {analytic}", i + 1);
        assert!(*g >= 1.0);
    }
    for h in r["horizons"].as_array().unwrap() {
        assert_eq!(h["solved"], 100, "{h}");
    }
}

#[test]
fn point_stabilisation_estimate_lies_below_the_proven_growth_bound() {
    // With the (3.6)-boundary weights the proof holds, so every estimated γ̂_k is at most
    // γ_k of (3.12); the certificate's own figures are the same with and without it.
    let plain = json(&["certify", "point-stabilization", "--n-max", "4", "--json"]);
    let r = json(&[
        "certify",
        "point-stabilization",
        "--n-max",
        "4",
        "--estimate",
        "60",
        "--json",
    ]);
    assert_eq!(
        plain["sections"]["certificate"],
        r["sections"]["certificate"]
    );
    assert_eq!(plain["sections"]["sequences"], r["sections"]["sequences"]);
    let rows = r["sections"]["estimate"]["gamma_estimate"]
        .as_array()
        .unwrap();
    assert_eq!(rows.len(), 4);
    for row in rows {
        let est = row["γ̂_k (estimate)"].as_f64().unwrap();
        let proven = row["γ_k (3.12)"].as_f64().unwrap();
        assert!(est >= 1.0 && est <= proven + 1e-9, "{row}");
        assert_eq!(row["failed solves"], 0);
    }
    let bad = nmpc(&[
        "certify",
        "point-stabilization",
        "--estimate",
        "10",
        "--no-wheel-limit",
    ]);
    assert!(!bad.status.success());
}

/// The zoo's CSTR has a terminal cost: `certify model` refuses it (the growth bounds are
/// for MPC without terminal ingredients) and, with `--drop-terminal-cost`, estimates the
/// MPC without it; the horizon it calls stabilising decreases V_N along the closed loops
/// from the sampled states (checked by the generated program against (2.37)).
#[test]
#[ignore = "builds an exported crate in release mode (several minutes)"]
fn certify_model_drops_a_terminal_cost_on_request() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("certify-model-cstr");
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("cstr.toml");
    std::fs::write(&config, CSTR_BOX).unwrap();
    let model =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/src/zoo/cstr_model.rs");
    let work = dir.join("work");
    let args = |extra: &[&'static str]| {
        let mut a = vec![
            "certify".to_string(),
            "model".into(),
            "--model".into(),
            model.to_str().unwrap().into(),
            "--config".into(),
            config.to_str().unwrap().into(),
            "--samples".into(),
            "100".into(),
            "--max-horizon".into(),
            "16".into(),
            "--work-dir".into(),
            work.to_str().unwrap().into(),
        ];
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let refused = nmpc(&args(&[]).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(!refused.status.success());
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(err.contains("--drop-terminal-cost"), "{err}");
    let r = json(
        &args(&["--drop-terminal-cost", "--json"])
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    assert_eq!(r["samples"], 100);
    let n = r["shortest_horizon"]
        .as_u64()
        .expect("a stabilising horizon up to K = 16");
    let loops = &r["closed_loops"];
    assert_eq!(loops["horizon"], n);
    assert_eq!(loops["failed_solves"], 0, "{loops}");
    assert_eq!(loops["decreasing"], loops["loops"], "{loops}");
    assert_eq!(loops["satisfied"], loops["loops"], "{loops}");
    // Failed solves are counted per horizon: solved + failed = samples.
    for h in r["horizons"].as_array().unwrap() {
        let failed: u64 = h["failed"]
            .as_object()
            .unwrap()
            .values()
            .map(|v| v.as_u64().unwrap())
            .sum();
        assert_eq!(h["solved"].as_u64().unwrap() + failed, 100, "{h}");
    }
}
