//! A uniform, printable view of the numbers a certificate computes.

use num_rational::BigRational;
use num_traits::ToPrimitive;
use std::fmt;

/// The value of one [`Figure`].
#[derive(Clone, Debug, PartialEq)]
pub enum FigureValue {
    /// An exact rational (displayed as `p/q ≈ decimal`).
    Exact(BigRational),
    /// A real number computed in floating point.
    Real(f64),
    /// A real number with an error bound or estimate: `value ± error`.
    RealWithError {
        /// The computed value.
        value: f64,
        /// Bound (or estimate, as the figure's description says) of `|value − exact|`.
        error: f64,
    },
    /// A count (a number of steps, a horizon).
    Integer(u64),
    /// A yes/no verdict.
    Bool(bool),
    /// Anything else (e.g. "none below the limit 500").
    Text(String),
}

impl FigureValue {
    /// The value as an `f64`, where that makes sense (`Bool` and `Text` give `None`).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            FigureValue::Exact(q) => q.to_f64(),
            FigureValue::Real(x) | FigureValue::RealWithError { value: x, .. } => Some(*x),
            FigureValue::Integer(n) => Some(*n as f64),
            FigureValue::Bool(_) | FigureValue::Text(_) => None,
        }
    }

    /// The value as a JSON value: exact rationals become
    /// `{"exact": "p/q", "approx": 1.23}`, reals with an error `{"value": .., "error": ..}`;
    /// non-finite reals become `null` (JSON has no NaN).
    pub fn to_json(&self) -> String {
        match self {
            FigureValue::Exact(q) => format!(
                "{{\"exact\":\"{}\",\"approx\":{}}}",
                q,
                json_number(q.to_f64().unwrap_or(f64::NAN))
            ),
            FigureValue::Real(x) => json_number(*x),
            FigureValue::RealWithError { value, error } => format!(
                "{{\"value\":{},\"error\":{}}}",
                json_number(*value),
                json_number(*error)
            ),
            FigureValue::Integer(n) => n.to_string(),
            FigureValue::Bool(b) => b.to_string(),
            FigureValue::Text(s) => json_string(s),
        }
    }
}

impl fmt::Display for FigureValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FigureValue::Exact(q) => {
                let approx = q.to_f64().unwrap_or(f64::NAN);
                if q.is_integer() {
                    write!(f, "{q}")
                } else {
                    write!(f, "{q} ≈ {}", display_real(approx))
                }
            }
            FigureValue::Real(x) => write!(f, "{}", display_real(*x)),
            FigureValue::RealWithError { value, error } => {
                write!(f, "{} ± {error:.1e}", display_real(*value))
            }
            FigureValue::Integer(n) => write!(f, "{n}"),
            FigureValue::Bool(b) => write!(f, "{}", if *b { "yes" } else { "no" }),
            FigureValue::Text(s) => write!(f, "{s}"),
        }
    }
}

/// Nine significant decimals, in scientific notation for very small or large magnitudes.
fn display_real(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e9).contains(&x.abs()) {
        format!("{x:.8e}")
    } else {
        format!("{x:.9}")
    }
}

/// One named number of a certificate, with the thesis equation it comes from.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// A stable machine-readable key, e.g. `"k_m_star"`.
    pub key: &'static str,
    /// A one-line human-readable description.
    pub description: &'static str,
    /// The thesis equation or theorem, e.g. `"(3.17)"`.
    pub equation: &'static str,
    /// The value.
    pub value: FigureValue,
}

impl Figure {
    /// A figure from its parts.
    pub fn new(
        key: &'static str,
        description: &'static str,
        equation: &'static str,
        value: FigureValue,
    ) -> Self {
        Figure {
            key,
            description,
            equation,
            value,
        }
    }
}

impl fmt::Display for Figure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:<28} {:<10} {}  ({})",
            self.key, self.equation, self.value, self.description
        )
    }
}

/// The figures as a JSON array of objects `{"key", "description", "equation", "value"}`.
pub fn figures_to_json(figures: &[Figure]) -> String {
    let items: Vec<String> = figures
        .iter()
        .map(|fig| {
            format!(
                "{{\"key\":{},\"description\":{},\"equation\":{},\"value\":{}}}",
                json_string(fig.key),
                json_string(fig.description),
                json_string(fig.equation),
                fig.value.to_json()
            )
        })
        .collect();
    format!("[{}]", items.join(","))
}

/// A JSON number; `null` for NaN and infinities, which JSON cannot represent.
pub(crate) fn json_number(x: f64) -> String {
    if x.is_finite() {
        // `{:?}` prints the shortest representation that round-trips (e.g. `0.1`, `1e-12`).
        format!("{x:?}")
    } else {
        "null".to_string()
    }
}

/// A JSON string literal with the mandatory escapes.
pub(crate) fn json_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for ch in s.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_bigint::BigInt;

    #[test]
    fn json_escapes_and_exact_values() {
        let figs = [
            Figure::new(
                "a\"b",
                "line\nbreak",
                "(1)",
                FigureValue::Exact(BigRational::new(BigInt::from(321), BigInt::from(25921))),
            ),
            Figure::new("n", "d", "(2)", FigureValue::Real(f64::NAN)),
        ];
        let json = figures_to_json(&figs);
        assert_eq!(
            json,
            "[{\"key\":\"a\\\"b\",\"description\":\"line\\nbreak\",\"equation\":\"(1)\",\
             \"value\":{\"exact\":\"321/25921\",\"approx\":0.012383781489911655}},\
             {\"key\":\"n\",\"description\":\"d\",\"equation\":\"(2)\",\"value\":null}]"
        );
    }
}
