//! Numbers that survive a JSON round trip bit for bit.
//!
//! A checkpoint must restore the optimizer exactly, so its reals are written as the text of
//! Rust's shortest round-trip formatting (`0.30000000000000004`, `NaN`, `inf`) and read back
//! with Rust's correctly rounded parser, whatever the JSON library does with numbers.

use serde::de::Error as _;
use serde::{Deserialize, Deserializer, Serializer};

fn parse(s: &str) -> Result<f64, String> {
    s.parse::<f64>()
        .map_err(|_| format!("`{s}` is not a number written by a checkpoint"))
}

/// One real as text.
pub mod real {
    use super::*;

    /// Writes `v` as text.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&v.to_string())
    }

    /// Reads a real written by [`serialize`].
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        let s = String::deserialize(d)?;
        parse(&s).map_err(D::Error::custom)
    }
}

/// A list of reals as texts.
pub mod reals {
    use super::*;

    /// Writes `v` as a list of texts.
    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|x| x.to_string()))
    }

    /// Reads a list written by [`serialize`].
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        let v = Vec::<String>::deserialize(d)?;
        v.iter()
            .map(|s| parse(s).map_err(D::Error::custom))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use serde::{Deserialize, Serialize};

    #[derive(Serialize, Deserialize, PartialEq, Debug)]
    struct T {
        #[serde(with = "super::real")]
        a: f64,
        #[serde(with = "super::reals")]
        b: Vec<f64>,
    }

    #[test]
    fn round_trip_is_exact() {
        let vals = vec![
            0.1 + 0.2,
            1.0 / 3.0,
            f64::MIN_POSITIVE,
            5e-324,
            -1.7976931348623157e308,
            f64::INFINITY,
            -0.0,
            123456.789e-17,
        ];
        for &a in &vals {
            let t = T { a, b: vals.clone() };
            let back: T = serde_json::from_str(&serde_json::to_string(&t).unwrap()).unwrap();
            assert_eq!(back.a.to_bits(), a.to_bits());
            for (x, y) in back.b.iter().zip(&vals) {
                assert_eq!(x.to_bits(), y.to_bits());
            }
        }
        let nan = T {
            a: f64::NAN,
            b: vec![],
        };
        let back: T = serde_json::from_str(&serde_json::to_string(&nan).unwrap()).unwrap();
        assert!(back.a.is_nan());
        assert!(serde_json::from_str::<T>(r#"{"a": "x", "b": []}"#).is_err());
    }
}
