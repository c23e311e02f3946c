//! The basis u⁺ is a combination of: `Basis` (monomials up to a degree, or typed functions),
//! parsed from text and expanded into the terms φ_k.

/// The functions u⁺ is a combination of.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Basis {
    /// All monomials of the sampled states up to this total degree, the constant included.
    Monomials(u32),
    /// Typed functions φ_k of the states.
    Functions(Vec<String>),
}

impl std::str::FromStr for Basis {
    type Err = String;

    /// `monomials:D` (or `poly:D`) or a comma-separated list of expressions (commas inside
    /// parentheses belong to the expression).
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        for prefix in ["monomials", "poly"] {
            if let Some(rest) = t.strip_prefix(prefix) {
                let rest = rest.trim();
                if rest.is_empty() {
                    return Ok(Self::Monomials(1));
                }
                if let Some(d) = rest.strip_prefix(':') {
                    return match d.trim().parse::<u32>() {
                        Ok(d) if d <= 8 => Ok(Self::Monomials(d)),
                        Ok(d) => Err(format!("monomial degree {d} is too high (at most 8)")),
                        Err(_) => Err(format!("`{}` is not a degree", d.trim())),
                    };
                }
            }
        }
        let mut terms = Vec::new();
        let mut depth = 0i32;
        let mut cur = String::new();
        for ch in t.chars() {
            match ch {
                '(' => depth += 1,
                ')' => depth -= 1,
                _ => {}
            }
            if (ch == ',' || ch == ';') && depth == 0 {
                terms.push(std::mem::take(&mut cur));
            } else {
                cur.push(ch);
            }
        }
        terms.push(cur);
        let terms: Vec<String> = terms.into_iter().map(|s| s.trim().to_string()).collect();
        if terms.iter().any(String::is_empty) {
            return Err(
                "the basis has an empty term (two commas in a row, or a trailing comma)".into(),
            );
        }
        Ok(Self::Functions(terms))
    }
}

impl Basis {
    /// The basis functions as expression text.
    pub fn terms(&self, states: &[String], sampled: &[usize]) -> Vec<String> {
        match self {
            Self::Functions(v) => v.clone(),
            Self::Monomials(d) => {
                let mut out = Vec::new();
                let k = sampled.len();
                let mut exps = vec![0u32; k];
                for total in 0..=*d {
                    monomials_of_degree(total, 0, &mut exps, &mut |e| {
                        let parts: Vec<String> = e
                            .iter()
                            .enumerate()
                            .filter(|(_, p)| **p > 0)
                            .map(|(i, &p)| {
                                let name = &states[sampled[i]];
                                if p == 1 {
                                    name.clone()
                                } else {
                                    format!("{name}^{p}")
                                }
                            })
                            .collect();
                        out.push(if parts.is_empty() {
                            "1".to_string()
                        } else {
                            parts.join("*")
                        });
                    });
                }
                out
            }
        }
    }
}

impl std::fmt::Display for Basis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Monomials(d) => write!(f, "monomials:{d}"),
            Self::Functions(v) => write!(f, "{}", v.join(", ")),
        }
    }
}

fn monomials_of_degree(left: u32, i: usize, exps: &mut Vec<u32>, emit: &mut dyn FnMut(&[u32])) {
    if i + 1 >= exps.len() {
        if let Some(last) = exps.len().checked_sub(1) {
            exps[last] = left;
            emit(exps);
            exps[last] = 0;
        } else if left == 0 {
            emit(exps);
        }
        return;
    }
    for p in (0..=left).rev() {
        exps[i] = p;
        monomials_of_degree(left - p, i + 1, exps, emit);
    }
    exps[i] = 0;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_parses_monomials_and_functions() {
        assert_eq!("monomials:3".parse::<Basis>(), Ok(Basis::Monomials(3)));
        assert_eq!(
            "x2, atan2(x1, x2) ,x1^2".parse::<Basis>(),
            Ok(Basis::Functions(vec![
                "x2".into(),
                "atan2(x1, x2)".into(),
                "x1^2".into()
            ]))
        );
        assert!("x1,,x2".parse::<Basis>().is_err());
        let names = vec!["x1".to_string(), "x2".to_string()];
        assert_eq!(
            Basis::Monomials(2).terms(&names, &[0, 1]),
            vec!["1", "x1", "x2", "x1^2", "x1*x2", "x2^2"]
        );
    }
}
