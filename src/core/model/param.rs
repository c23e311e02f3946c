//! A scenario's parameter: a nominal value, and, when the plant is uncertain, the range
//! of values the plant may have. In TOML either `b = 5.0` or
//! `b = { value = 5.0, range = [4.5, 6.0] }`.
//!
//! Semantics: a range is the plant's uncertainty, so f and g hold for every value in it;
//! the controller (u±, a typed H and the automatic H) is implemented with the nominal
//! `value`, since it cannot know the true one.

use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// One `[params]` entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    /// The nominal value: what the controller is implemented with (and every point
    /// evaluation of the plant uses unless told otherwise).
    pub value: f64,
    /// The plant's uncertainty `[lo, hi]` (None: the value is exact).
    pub range: Option<[f64; 2]>,
}

impl From<f64> for Param {
    fn from(value: f64) -> Self {
        Self { value, range: None }
    }
}

impl Param {
    /// An uncertain parameter.
    pub fn uncertain(value: f64, range: [f64; 2]) -> Self {
        Self {
            value,
            range: Some(range),
        }
    }

    /// What is wrong with it, in words naming `name` (None: nothing).
    pub fn problem(&self, name: &str) -> Option<String> {
        if !self.value.is_finite() {
            return Some(format!("parameter `{name}` = {} is not finite", self.value));
        }
        let [lo, hi] = self.range?;
        if !(lo.is_finite() && hi.is_finite()) {
            return Some(format!(
                "parameter `{name}`: range [{lo}, {hi}] must be finite"
            ));
        }
        if lo > hi {
            return Some(format!(
                "parameter `{name}`: range [{lo}, {hi}] is empty: need lo ≤ hi"
            ));
        }
        if !(lo..=hi).contains(&self.value) {
            return Some(format!(
                "parameter `{name}`: value {} is outside its range [{lo}, {hi}]",
                self.value
            ));
        }
        None
    }
}

impl Serialize for Param {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        match self.range {
            None => s.serialize_f64(self.value),
            Some(range) => {
                let mut st = s.serialize_struct("Param", 2)?;
                st.serialize_field("value", &self.value)?;
                st.serialize_field("range", &range)?;
                st.end()
            }
        }
    }
}

struct ParamVisitor;

impl<'de> Visitor<'de> for ParamVisitor {
    type Value = Param;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a number or a table { value = …, range = [lo, hi] }")
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Param, E> {
        Ok(v.into())
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Param, E> {
        Ok((v as f64).into())
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Param, E> {
        Ok((v as f64).into())
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Param, A::Error> {
        let (mut value, mut range) = (None, None);
        while let Some(key) = map.next_key::<String>()? {
            match key.as_str() {
                "value" => value = Some(map.next_value::<f64>()?),
                "range" => range = Some(map.next_value::<[f64; 2]>()?),
                other => return Err(de::Error::unknown_field(other, &["value", "range"])),
            }
        }
        let value = value.ok_or_else(|| de::Error::missing_field("value"))?;
        Ok(Param { value, range })
    }
}

impl<'de> Deserialize<'de> for Param {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(ParamVisitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Deserialize, Serialize)]
    struct T {
        params: std::collections::BTreeMap<String, Param>,
    }

    #[test]
    fn both_forms_parse_and_round_trip() {
        let t: T =
            toml::from_str("[params]\na = 2\nb = 5.0\nc = { value = 5.0, range = [4.5, 6.0] }\n")
                .unwrap();
        assert_eq!(t.params["a"], Param::from(2.0));
        assert_eq!(t.params["c"], Param::uncertain(5.0, [4.5, 6.0]));
        let back: T = toml::from_str(&toml::to_string(&t).unwrap()).unwrap();
        assert_eq!(back.params, t.params);
    }

    #[test]
    fn bad_ranges_are_named() {
        let p = |v, r| Param::uncertain(v, r).problem("b").unwrap();
        assert!(p(5.0, [6.0, 4.5]).contains("empty"));
        assert!(p(7.0, [4.5, 6.0]).contains("outside"));
        assert!(p(5.0, [f64::NEG_INFINITY, 6.0]).contains("finite"));
        let e = toml::from_str::<T>("[params]\nb = { value = 1.0, rang = [0, 2] }\n")
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("rang") && e.contains("line 2"), "{e}");
    }
}
