//! A uniform, printable view of the numbers a certificate computes.

use std::borrow::Cow;
use std::fmt;

use num_rational::BigRational;
use num_traits::ToPrimitive;
use serde::de::{self, Error as _};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::exact::parse_decimal;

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
}

/// The serialised form: an exact rational is `{"exact": "p/q", "approx": 1.23}` (the
/// exact value as text, its nearest double beside it), a real with an error
/// `{"value": .., "error": ..}`, a real, a count, a verdict and a text are the plain
/// number, boolean and string; non-finite reals are `null` (JSON has no NaN).
impl Serialize for FigureValue {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            FigureValue::Exact(q) => {
                let mut map = serializer.serialize_map(Some(2))?;
                map.serialize_entry("exact", &q.to_string())?;
                map.serialize_entry("approx", &Nullable(q.to_f64().unwrap_or(f64::NAN)))?;
                map.end()
            }
            FigureValue::Real(x) => Nullable(*x).serialize(serializer),
            FigureValue::RealWithError { value, error } => {
                let mut map = serializer.serialize_map(Some(2))?;
                map.serialize_entry("value", &Nullable(*value))?;
                map.serialize_entry("error", &Nullable(*error))?;
                map.end()
            }
            FigureValue::Integer(n) => serializer.serialize_u64(*n),
            FigureValue::Bool(b) => serializer.serialize_bool(*b),
            FigureValue::Text(s) => serializer.serialize_str(s),
        }
    }
}

/// Reads the form [`Serialize`] writes. Two values do not come back as they were: a
/// non-finite real (written as `null`) is read as NaN, and a real that is a whole
/// non-negative number written without a fraction (`2`, as other writers than serde_json
/// may print `2.0`) is read as an [`Integer`](FigureValue::Integer).
impl<'de> Deserialize<'de> for FigureValue {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct ExactWire {
            exact: String,
            #[allow(dead_code)]
            approx: Nullable,
        }
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct ErrorWire {
            value: Nullable,
            error: Nullable,
        }
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Wire {
            Bool(bool),
            Integer(u64),
            Real(Nullable),
            Text(String),
            Exact(ExactWire),
            WithError(ErrorWire),
        }
        Ok(match Wire::deserialize(deserializer)? {
            Wire::Bool(b) => FigureValue::Bool(b),
            Wire::Integer(n) => FigureValue::Integer(n),
            Wire::Real(x) => FigureValue::Real(x.0),
            Wire::Text(s) => FigureValue::Text(s),
            Wire::Exact(ExactWire { exact, .. }) => FigureValue::Exact(
                parse_decimal(&exact).map_err(|e| D::Error::custom(e.to_string()))?,
            ),
            Wire::WithError(ErrorWire { value, error }) => FigureValue::RealWithError {
                value: value.0,
                error: error.0,
            },
        })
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
///
/// Serialised as `{"key", "description", "equation", "value"}` (the value as
/// [`FigureValue`] writes it). The texts are borrowed from the certificate's code when it
/// makes the figure, and owned when a figure is read back.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Figure {
    /// A stable machine-readable key, e.g. `"k_m_star"`.
    pub key: Cow<'static, str>,
    /// A one-line human-readable description.
    pub description: Cow<'static, str>,
    /// The thesis equation or theorem, e.g. `"(3.17)"`.
    pub equation: Cow<'static, str>,
    /// The value.
    pub value: FigureValue,
}

impl Figure {
    /// A figure from its parts.
    pub fn new(
        key: impl Into<Cow<'static, str>>,
        description: impl Into<Cow<'static, str>>,
        equation: impl Into<Cow<'static, str>>,
        value: FigureValue,
    ) -> Self {
        Figure {
            key: key.into(),
            description: description.into(),
            equation: equation.into(),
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

/// A real that is written as `null` when it is not finite (JSON has no NaN or infinity)
/// and read back from `null` as NaN. A missing value is an error, not a NaN.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Nullable(pub(crate) f64);

impl Serialize for Nullable {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        if self.0.is_finite() {
            serializer.serialize_f64(self.0)
        } else {
            serializer.serialize_none()
        }
    }
}

impl<'de> Deserialize<'de> for Nullable {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> de::Visitor<'de> for Visitor {
            type Value = Nullable;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a number or null")
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<Nullable, E> {
                Ok(Nullable(x))
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> Result<Nullable, E> {
                Ok(Nullable(x as f64))
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<Nullable, E> {
                Ok(Nullable(x as f64))
            }
            fn visit_unit<E: de::Error>(self) -> Result<Nullable, E> {
                Ok(Nullable(f64::NAN))
            }
            fn visit_none<E: de::Error>(self) -> Result<Nullable, E> {
                Ok(Nullable(f64::NAN))
            }
        }
        // `deserialize_any`, not `deserialize_option`: a missing field must stay an error
        // (serde reads a missing field through `deserialize_option` as `None`).
        deserializer.deserialize_any(Visitor)
    }
}

/// `#[serde(with = "nullable")]` for `f64` fields and `nullable::seq` for `Vec<f64>`
/// fields: non-finite values are written as `null` and read back as NaN ([`Nullable`]).
pub(crate) mod nullable {
    use super::Nullable;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub(crate) fn serialize<S: Serializer>(x: &f64, serializer: S) -> Result<S::Ok, S::Error> {
        Nullable(*x).serialize(serializer)
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<f64, D::Error> {
        Nullable::deserialize(deserializer).map(|x| x.0)
    }

    /// The same for sequences.
    pub(crate) mod seq {
        use super::Nullable;
        use serde::{Deserialize, Deserializer, Serializer};

        pub(crate) fn serialize<S: Serializer>(
            v: &[f64],
            serializer: S,
        ) -> Result<S::Ok, S::Error> {
            serializer.collect_seq(v.iter().map(|x| Nullable(*x)))
        }

        pub(crate) fn deserialize<'de, D: Deserializer<'de>>(
            deserializer: D,
        ) -> Result<Vec<f64>, D::Error> {
            Vec::<Nullable>::deserialize(deserializer).map(|v| v.into_iter().map(|x| x.0).collect())
        }
    }

    /// The same for sequences of sequences.
    pub(crate) mod seqs {
        use super::Nullable;
        use serde::ser::SerializeSeq;
        use serde::{Deserialize, Deserializer, Serializer};

        pub(crate) fn serialize<S: Serializer>(
            v: &[Vec<f64>],
            serializer: S,
        ) -> Result<S::Ok, S::Error> {
            let mut seq = serializer.serialize_seq(Some(v.len()))?;
            for inner in v {
                let inner: Vec<Nullable> = inner.iter().map(|x| Nullable(*x)).collect();
                seq.serialize_element(&inner)?;
            }
            seq.end()
        }

        pub(crate) fn deserialize<'de, D: Deserializer<'de>>(
            deserializer: D,
        ) -> Result<Vec<Vec<f64>>, D::Error> {
            Vec::<Vec<Nullable>>::deserialize(deserializer).map(|v| {
                v.into_iter()
                    .map(|inner| inner.into_iter().map(|x| x.0).collect())
                    .collect()
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_bigint::BigInt;

    fn exact(n: i64, d: i64) -> FigureValue {
        FigureValue::Exact(BigRational::new(BigInt::from(n), BigInt::from(d)))
    }

    #[test]
    fn json_escapes_and_exact_values() {
        let figs = [
            Figure::new("a\"b", "line\nbreak", "(1)", exact(321, 25921)),
            Figure::new("n", "d", "(2)", FigureValue::Real(f64::NAN)),
        ];
        let json = serde_json::to_string(&figs).unwrap();
        assert_eq!(
            json,
            "[{\"key\":\"a\\\"b\",\"description\":\"line\\nbreak\",\"equation\":\"(1)\",\
             \"value\":{\"exact\":\"321/25921\",\"approx\":0.012383781489911655}},\
             {\"key\":\"n\",\"description\":\"d\",\"equation\":\"(2)\",\"value\":null}]"
        );
    }

    #[test]
    fn every_value_reads_back_as_written() {
        let values = [
            exact(321, 25921),
            exact(-3, 4),
            exact(80, 1),
            FigureValue::Real(0.1),
            FigureValue::Real(-2.5e-300),
            FigureValue::Real(2.0),
            FigureValue::RealWithError {
                value: 6.93,
                error: 1e-12,
            },
            FigureValue::Integer(161),
            FigureValue::Bool(false),
            FigureValue::Text("none below the limit 500".into()),
        ];
        for v in values {
            let json = serde_json::to_string(&v).unwrap();
            let back: FigureValue = serde_json::from_str(&json).unwrap();
            assert_eq!(back, v, "{json}");
        }
        let fig = Figure::new("alpha_2_bar", "supremum of α_2", "(3.18)", exact(1, 3));
        let back: Figure = serde_json::from_str(&serde_json::to_string(&fig).unwrap()).unwrap();
        assert_eq!(back, fig);
    }

    #[test]
    fn non_finite_reals_are_null_and_read_back_as_nan() {
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let v = FigureValue::RealWithError {
                value: x,
                error: 0.5,
            };
            let json = serde_json::to_string(&v).unwrap();
            assert_eq!(json, "{\"value\":null,\"error\":0.5}");
            match serde_json::from_str(&json).unwrap() {
                FigureValue::RealWithError { value, error } => {
                    assert!(value.is_nan());
                    assert_eq!(error, 0.5);
                }
                other => panic!("{other:?}"),
            }
        }
        let back: FigureValue = serde_json::from_str("null").unwrap();
        assert!(matches!(back, FigureValue::Real(x) if x.is_nan()));
    }

    #[test]
    fn malformed_values_are_errors() {
        for bad in [
            "{}",
            "{\"value\":1.0}",
            "{\"exact\":\"1/0\",\"approx\":null}",
            "{\"exact\":\"1/3\",\"approx\":0.3,\"extra\":1}",
            "[1]",
        ] {
            assert!(serde_json::from_str::<FigureValue>(bad).is_err(), "{bad}");
        }
    }
}
