//! Numbers and names as the user reads them: exact decimals for proofs, short ones for
//! measurements, plain ASCII for figure titles, safe file names.

/// A number as the shortest decimal that reads back as the same float (`0.3`, `-10`,
/// `1e-7`): for values that came from the user or from exact arithmetic.
pub fn number(v: f64) -> String {
    if v.is_nan() {
        return "NaN".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf" } else { "-inf" }.into();
    }
    let v = v + 0.0;
    let mut buf = ryu::Buffer::new();
    let s = buf.format_finite(v);
    s.strip_suffix(".0").unwrap_or(s).to_string()
}

/// A measured number to four significant digits (`0.3127`, `-12.5`, `1.25e-7`), for
/// readouts and plot labels.
pub fn number_short(v: f64) -> String {
    if !v.is_finite() || v == 0.0 {
        return number(v);
    }
    let mag = v.abs().log10().floor() as i32;
    if (-4..=6).contains(&mag) {
        let decimals = (3 - mag).max(0) as usize;
        let s = format!("{v:.decimals$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        if s == "-0" { "0".into() } else { s }
    } else {
        let s = format!("{v:.3e}");
        // 1.250e-7 → 1.25e-7
        match s.split_once('e') {
            Some((m, e)) => {
                let m = if m.contains('.') {
                    m.trim_end_matches('0').trim_end_matches('.')
                } else {
                    m
                };
                format!("{m}e{e}")
            }
            None => s,
        }
    }
}

/// A point as the user reads it, `(-10, 2)`: each coordinate by [`number_short`].
pub fn point(x: &[f64]) -> String {
    let parts: Vec<String> = x.iter().map(|&v| number_short(v)).collect();
    format!("({})", parts.join(", "))
}

/// "N undefined points (NaN/inf), first at (x, y)": never a Rust debug string.
pub fn undefined_points(count: usize, first: Option<&[f64]>) -> String {
    match first {
        Some(at) => format!("{count} undefined points (NaN/inf), first at {}", point(at)),
        None => format!("{count} undefined points (NaN/inf)"),
    }
}

/// Replaces characters the default egui font cannot draw (superscript ±, combining marks,
/// some arrows) with plain equivalents, for text that comes from the core or from files.
pub fn plain(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '⁺' => out.push('+'),
            '⁻' => out.push('-'),
            '\u{0304}' | '\u{0305}' => out.push_str("_bar"),
            '→' => out.push_str("->"),
            '∇' => out.push_str("grad "),
            'ᵀ' => out.push_str("^T"),
            '✔' | '✓' => out.push_str("ok"),
            '✘' | '✗' => out.push('x'),
            c if (c as u32) >= 0x1F000 => {}
            c => out.push(c),
        }
    }
    out
}

pub(super) fn sanitize(name: &str) -> String {
    let mut s = String::with_capacity(name.len());
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c.to_ascii_lowercase());
        } else if !s.ends_with('_') {
            s.push('_');
        }
    }
    let s = s.trim_matches('_').to_string();
    if s.is_empty() { "scenario".into() } else { s }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn division_by_zero_undefined_points_read_without_debug() {
        let s = undefined_points(161, Some(&[-10.0, 2.0]));
        assert_eq!(s, "161 undefined points (NaN/inf), first at (-10, 2)");
        assert!(!s.contains("Some") && !s.contains('['));
        assert_eq!(point(&[4.949105421281557, -0.25]), "(4.949, -0.25)");
    }
}
