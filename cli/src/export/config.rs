//! `controller.toml`: the horizon, bounds, parameters and solver settings an exported
//! controller is built from.
//!
//! The file is read by `nmpc export` into the runtime's own types (`Bounds`,
//! `SqpSettings`, with the runtime's `serde` feature) and its values are written into the
//! exported crate as Rust code (`config()` of its `controller` module), so the controller
//! needs no TOML parser at run time and depends on `nmpc-runtime` only. Every key is
//! optional; unknown keys are errors (a misspelt key must not be silently ignored).
//!
//! ```toml
//! horizon = 2            # N, prediction horizon in intervals
//! dt = 0.025             # interval length [s]; needed by continuous-time models only
//! params = []            # p, the same on every stage (NP values)
//! qp = "riccati"         # the exported crate's QP backend, or "clarabel"
//!
//! [bounds]               # each NX / NU / NG / NGT values; ±inf (TOML `inf`) = no bound
//! state_lower = [-2.0, -2.0, -3.2]
//! state_upper = [2.0, 2.0, 3.2]
//! control_lower = [-1.0, -1.0, -1.0]
//! control_upper = [1.0, 1.0, 1.0]
//! path_lower = [-12.0, -12.0, -12.0, -12.0]
//! path_upper = [12.0, 12.0, 12.0, 12.0]
//! terminal_lower = []
//! terminal_upper = []
//!
//! [solver]               # SqpSettings; the defaults are the runtime's
//! max_iter = 50
//! max_time_ms = 10.0     # optional wall-clock limit per solve
//! tol_stationarity = 1e-6
//! tol_primal = 1e-8
//! tol_complementarity = 1e-6
//! hessian = "exact"      # or "cost-only"
//! regularization = "clip"   # "mirror", "none"
//! min_eigenvalue = 1e-8
//! reduced_hessian_test = true   # keep the exact Hessian where the QP is convex as it is
//! damping = 0.0   # Levenberg–Marquardt factor, fades with the stationarity residual
//! globalization = "filter"   # or "merit-line-search", "full-step"
//! second_order_correction = true   # the filter's correction of rejected full steps
//! armijo = 1e-4
//! backtrack = 0.5
//! min_step = 1e-6
//! penalty_factor = 1.5
//! warm_start = "shift-propagate"   # "shift-repeat-penultimate", "shift-duplicate", "previous", "cold"
//! mode = "full"          # or "real-time-iteration"
//!
//! [example]              # the example binary's closed loop
//! x0 = [2.0, 2.0, 3.14159]
//! steps = 100
//! ```

use std::ops::Range;

use nmpc_runtime::{Bounds, SoftConstraints, SqpSettings};
use serde::{Deserialize, Serialize};

use super::ModelShape;

/// The whole file: the runtime's `ControllerConfig` (`horizon`, `dt`, `params`, `[bounds]`
/// read as [`Bounds`], `[solver]` read as [`SqpSettings`], `[soft.*]` read as
/// [`SoftConstraints`], by their own `serde` implementations) plus what only the exporter uses: `qp`, the backend the crate is built
/// with, and `[example]`. Here `horizon` and `dt` are optional (defaults 10 and 0.1; a
/// continuous-time model needs `dt`).
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// Prediction horizon N (intervals), default 10.
    pub horizon: Option<usize>,
    /// Interval length (s); required for continuous-time models, default 0.1.
    pub dt: Option<f64>,
    /// Parameters of every stage (NP values, default zeros).
    pub params: Option<Vec<f64>>,
    /// The QP backend of the exported crate (default: Riccati).
    pub qp: Option<QpBackend>,
    /// Bounds, each vector optional (unbounded when absent).
    #[serde(default)]
    pub bounds: Bounds,
    /// Solver settings, each optional (the runtime's defaults).
    #[serde(default)]
    pub solver: SqpSettings,
    /// Soft constraints (`[soft.state]`, `[soft.path]`, `[soft.terminal]`; default none).
    #[serde(default)]
    pub soft: SoftConstraints,
    /// The example's closed loop.
    #[serde(default)]
    pub example: ExampleConfig,
}

/// The QP backend.
///
/// The default is the Riccati backend: it is allocation-free and the faster one on the
/// thesis' models, and with it the exported crate builds the runtime without its `clarabel`
/// feature, so that no proc-macro crate is anywhere in its dependency tree. Clarabel (which
/// brings derive_builder, enum_dispatch, thiserror and serde_derive) is the choice for
/// problems the Riccati backend refuses (a control neither penalised nor bounded) or when
/// infeasibility certificates matter.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum QpBackend {
    /// Clarabel (general sparse interior point).
    Clarabel,
    /// The Riccati-recursion interior point (needs every control penalised or bounded).
    #[default]
    Riccati,
}

/// `[example]`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ExampleConfig {
    /// Initial state (NX values, default: ones).
    pub x0: Option<Vec<f64>>,
    /// Closed-loop steps (default 50).
    pub steps: Option<usize>,
}

/// A configuration checked against the model and with every default filled in.
#[derive(Clone, Debug, PartialEq)]
pub struct Resolved {
    /// N.
    pub horizon: usize,
    /// Interval length (s).
    pub dt: f64,
    /// Stage parameters (NP).
    pub params: Vec<f64>,
    /// `(lower, upper)` of the states, controls, path and terminal constraints; ±∞ where
    /// unbounded.
    pub state: (Vec<f64>, Vec<f64>),
    /// Control bounds.
    pub control: (Vec<f64>, Vec<f64>),
    /// Path-constraint bounds.
    pub path: (Vec<f64>, Vec<f64>),
    /// Terminal-constraint bounds.
    pub terminal: (Vec<f64>, Vec<f64>),
    /// QP backend.
    pub qp: QpBackend,
    /// SQP settings.
    pub settings: SqpSettings,
    /// Soft constraints, checked against the model's sizes.
    pub soft: SoftConstraints,
    /// The example's initial state.
    pub x0: Vec<f64>,
    /// The example's steps.
    pub steps: usize,
}

/// A configuration error: a message and, when it comes from the TOML parser, the byte
/// range in the file.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError {
    /// What is wrong.
    pub message: String,
    /// Where, as a byte range of the file (if known).
    pub span: Option<Range<usize>>,
}

impl ConfigError {
    fn new(message: impl Into<String>) -> Self {
        ConfigError {
            message: message.into(),
            span: None,
        }
    }
}

/// Parses the file's text.
pub fn parse(text: &str) -> Result<ControllerConfig, ConfigError> {
    toml::from_str(text).map_err(|e| ConfigError {
        message: e.message().to_string(),
        span: e.span(),
    })
}

/// Checks `config` against the model's sizes and fills in the defaults.
pub fn resolve(config: &ControllerConfig, shape: &ModelShape) -> Result<Resolved, ConfigError> {
    let horizon = config.horizon.unwrap_or(10);
    if horizon == 0 {
        return Err(ConfigError::new("horizon must be at least 1"));
    }
    let dt = config.dt.unwrap_or(0.1);
    if !(dt.is_finite() && dt > 0.0) {
        return Err(ConfigError::new(format!(
            "dt must be finite and positive, got {dt}"
        )));
    }
    if shape.continuous && config.dt.is_none() {
        return Err(ConfigError::new(
            "the model is continuous-time: set the interval length `dt` (seconds)",
        ));
    }
    let params = vector("params", &config.params, shape.np, 0.0, true)?;
    let b = &config.bounds;
    let pair = |what: &str,
                lo: &Option<Vec<f64>>,
                hi: &Option<Vec<f64>>,
                n: usize|
     -> Result<(Vec<f64>, Vec<f64>), ConfigError> {
        let lower = vector(
            &format!("bounds.{what}_lower"),
            lo,
            n,
            f64::NEG_INFINITY,
            false,
        )?;
        let upper = vector(&format!("bounds.{what}_upper"), hi, n, f64::INFINITY, false)?;
        for i in 0..n {
            if lower[i] > upper[i] || lower[i] == f64::INFINITY || upper[i] == f64::NEG_INFINITY {
                return Err(ConfigError::new(format!(
                    "bounds.{what}: entry {i} has an empty interval [{}, {}]",
                    lower[i], upper[i]
                )));
            }
        }
        Ok((lower, upper))
    };
    let state = pair("state", &b.state_lower, &b.state_upper, shape.nx)?;
    let control = pair("control", &b.control_lower, &b.control_upper, shape.nu)?;
    let path = pair("path", &b.path_lower, &b.path_upper, shape.ng)?;
    let terminal = pair("terminal", &b.terminal_lower, &b.terminal_upper, shape.ngt)?;
    let settings = config.solver.clone();
    settings
        .validate()
        .map_err(|e| ConfigError::new(format!("solver: {e}")))?;
    let soft = config.soft.clone();
    for (what, weights, n) in [
        ("soft.state", &soft.state, shape.nx),
        ("soft.path", &soft.path, shape.ng),
        ("soft.terminal", &soft.terminal, shape.ngt),
    ] {
        if let Some(w) = weights {
            w.validate(what, n)
                .map_err(|e| ConfigError::new(e.to_string()))?;
        }
    }
    let x0 = vector("example.x0", &config.example.x0, shape.nx, 1.0, true)?;
    Ok(Resolved {
        horizon,
        dt,
        params,
        state,
        control,
        path,
        terminal,
        qp: config.qp.unwrap_or_default(),
        settings,
        soft,
        x0,
        steps: config.example.steps.unwrap_or(50),
    })
}

/// A vector of `n` values (`fill` when absent); NaN is never allowed, infinities only
/// where `finite` is false.
fn vector(
    what: &str,
    v: &Option<Vec<f64>>,
    n: usize,
    fill: f64,
    finite: bool,
) -> Result<Vec<f64>, ConfigError> {
    let Some(v) = v else {
        return Ok(vec![fill; n]);
    };
    if v.len() != n {
        return Err(ConfigError::new(format!(
            "{what}: the model needs {n} values, got {}",
            v.len()
        )));
    }
    if let Some(i) = v
        .iter()
        .position(|x| x.is_nan() || (finite && !x.is_finite()))
    {
        return Err(ConfigError::new(format!(
            "{what}: entry {i} is {}, which is not allowed here",
            v[i]
        )));
    }
    Ok(v.clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape() -> ModelShape {
        ModelShape {
            name: "m".into(),
            nx: 2,
            nu: 1,
            np: 0,
            ng: 0,
            ngt: 0,
            continuous: false,
        }
    }

    #[test]
    fn defaults_fill_every_field() {
        let r = resolve(&parse("").unwrap(), &shape()).unwrap();
        assert_eq!(r.horizon, 10);
        assert_eq!(r.state.0, vec![f64::NEG_INFINITY; 2]);
        assert_eq!(r.control.1, vec![f64::INFINITY]);
        assert_eq!(r.settings, SqpSettings::default());
        assert_eq!(r.qp, QpBackend::Riccati);
    }

    #[test]
    fn values_are_read_and_checked() {
        let text = "horizon = 3\nqp = \"clarabel\"\n[bounds]\ncontrol_lower = [-1.0]\n\
                    control_upper = [inf]\n[solver]\nmode = \"real-time-iteration\"\n\
                    max_iter = 7\nmax_time_ms = 2.5\n";
        let r = resolve(&parse(text).unwrap(), &shape()).unwrap();
        assert_eq!(r.horizon, 3);
        assert_eq!(r.control, (vec![-1.0], vec![f64::INFINITY]));
        assert_eq!(r.qp, QpBackend::Clarabel);
        assert_eq!(r.settings.mode, nmpc_runtime::SqpMode::RealTimeIteration);
        assert_eq!(r.settings.max_iter, 7);
        assert_eq!(
            r.settings.max_time,
            Some(std::time::Duration::from_micros(2500))
        );
    }

    #[test]
    fn errors_name_the_key() {
        let e = parse("horizon = 2\nhorizn = 3\n").unwrap_err();
        assert!(e.message.contains("horizn"), "{}", e.message);
        assert_eq!(e.span, Some(12..18));
        let bad = |text: &str| {
            resolve(&parse(text).unwrap(), &shape())
                .unwrap_err()
                .message
        };
        assert!(bad("[bounds]\nstate_lower = [0.0]").contains("needs 2 values"));
        assert!(
            bad("[bounds]\ncontrol_lower = [1.0]\ncontrol_upper = [0.0]")
                .contains("empty interval")
        );
        let parse_error = |text: &str| parse(text).unwrap_err();
        let e = parse_error("[solver]\nhessian = \"newton\"");
        assert!(
            e.message
                .contains("unknown variant `newton`, expected `exact` or `cost-only`"),
            "{}",
            e.message
        );
        assert_eq!(e.span, Some(19..27)); // the value `"newton"`
        let e = parse_error("[solver]\nmax_time_ms = -1.0");
        assert!(e.message.contains("finite and positive"), "{}", e.message);
        let e = parse_error("[solver]\nqp = \"riccati\"");
        assert!(e.message.contains("unknown field `qp`"), "{}", e.message);
        assert!(bad("[solver]\nbacktrack = 2.0").contains("backtrack"));
        assert!(bad("params = [1.0]").contains("needs 0 values"));
        assert!(bad("horizon = 0").contains("at least 1"));
    }
}
