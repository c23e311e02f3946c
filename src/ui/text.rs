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
    significant(v, 4, 7)
}

/// `v` (finite, non-zero) to `digits` significant digits, trailing zeros dropped: fixed
/// point for magnitudes 10⁻⁴ ≤ |v| < 10^`fixed_below`, else `1.25e-7`.
fn significant(v: f64, digits: i32, fixed_below: i32) -> String {
    let mag = v.abs().log10().floor() as i32;
    if (-4..fixed_below).contains(&mag) {
        let decimals = (digits - 1 - mag).max(0) as usize;
        let s = format!("{v:.decimals$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        if s == "-0" { "0".into() } else { s }
    } else {
        let precision = (digits - 1) as usize;
        let s = format!("{v:.precision$e}");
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

/// A number for display in a widget (a slider's or drag value's text): the shortest
/// decimal that reads back as the same float where that has at most six significant digits
/// (`2`, `0.35`, `1e300`), else six significant digits (`4.94911`, `1.23457e-7`); never
/// the hundreds of digits a plain `{}` of 1e300 prints.
pub fn display(v: f64) -> String {
    if !v.is_finite() || v == 0.0 {
        return number(v);
    }
    let exact = number(v);
    let mantissa = exact.split('e').next().unwrap_or(&exact);
    let digits = mantissa
        .chars()
        .filter(char::is_ascii_digit)
        .collect::<String>()
        .trim_start_matches('0')
        .len();
    if digits <= 6 {
        return exact;
    }
    significant(v, 6, 6)
}

/// Reads what [`display`] wrote, or any number typed (`1e300`, `−2` with a Unicode minus).
pub fn parse_display(s: &str) -> Option<f64> {
    s.trim()
        .replace('−', "-")
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite())
}

/// A drag value that shows and reads its number by [`display`].
pub fn short_drag(d: egui::DragValue<'_>) -> egui::DragValue<'_> {
    d.custom_formatter(|v, _| display(v))
        .custom_parser(parse_display)
}

/// A slider whose number shows and reads by [`display`].
pub fn short_slider(s: egui::Slider<'_>) -> egui::Slider<'_> {
    s.custom_formatter(|v, _| display(v))
        .custom_parser(parse_display)
}

/// The share of C_d a certificate proved ([`percent`]); never "100%" while a box is
/// undecided or fails, however small its volume.
pub fn certified_percent(c: &crate::core::verify::certify::Certificate) -> String {
    let whole = c.undecided == 0 && c.counterexample_boxes == 0;
    let fraction = if whole {
        c.certified_fraction
    } else {
        c.certified_fraction.min(1.0 - f64::EPSILON)
    };
    percent(fraction)
}

/// A fraction in [0, 1] as a percentage that is never rounded up to "100%" nor down to
/// "0%" (99.96% reads 99.9%, 0.02% reads < 0.1%): a share of C_d said whole must be whole.
pub fn percent(fraction: f64) -> String {
    let p = 100.0 * fraction;
    if !p.is_finite() {
        "?%".into()
    } else if p >= 100.0 {
        "100%".into()
    } else if p <= 0.0 {
        "0%".into()
    } else if p < 0.1 {
        "< 0.1%".into()
    } else {
        format!("{:.1}%", (p * 10.0).floor() / 10.0)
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

/// Name of the fallback font [`install_fonts`] adds.
pub const FALLBACK_FONT: &str = "DejaVuSans";

/// Adds DejaVu Sans behind egui's default fonts (proportional and monospace), so that
/// every glyph the UI and the scenarios use draws (⁺ ⁻ → ∇ ᵀ ∞ Σ, combining macrons).
/// Cheap when already installed; called before any text is laid out in a pass, it applies
/// to that pass.
pub fn install_fonts(ctx: &egui::Context) {
    let families = [egui::FontFamily::Proportional, egui::FontFamily::Monospace]
        .into_iter()
        .map(|family| egui::epaint::text::InsertFontFamily {
            family,
            priority: egui::epaint::text::FontPriority::Lowest,
        })
        .collect();
    ctx.add_font(egui::epaint::text::FontInsert::new(
        FALLBACK_FONT,
        egui::FontData::from_static(dejavu::sans::regular()),
        families,
    ));
}

/// A region of the switching function as the report writes it: S⁺, S⁻, Σ, undefined.
pub fn region_symbol(r: crate::core::analysis::Region) -> &'static str {
    use crate::core::analysis::Region;
    match r {
        Region::SPlus => "S⁺",
        Region::SMinus => "S⁻",
        Region::Sigma => "Σ",
        Region::Undefined => "undefined",
    }
}

/// Text from the core or from files as drawn: combining bars (which egui's layout does not
/// place over their letter) written `_bar`, pictographs (which no installed font has)
/// dropped, check marks spelled out; everything else as written (the fonts have it).
pub fn plain(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '\u{0304}' | '\u{0305}' => out.push_str("_bar"),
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
    fn a_percentage_is_whole_only_when_the_fraction_is() {
        assert_eq!(percent(1.0), "100%");
        assert_eq!(percent(0.99996), "99.9%");
        assert_eq!(percent(0.5), "50.0%");
        assert_eq!(percent(0.0), "0%");
        assert_eq!(percent(2e-4), "< 0.1%");
        assert_eq!(percent(0.0019), "0.1%");
    }

    #[test]
    fn division_by_zero_undefined_points_read_without_debug() {
        let s = undefined_points(161, Some(&[-10.0, 2.0]));
        assert_eq!(s, "161 undefined points (NaN/inf), first at (-10, 2)");
        assert!(!s.contains("Some") && !s.contains('['));
        assert_eq!(point(&[4.949105421281557, -0.25]), "(4.949, -0.25)");
    }

    #[test]
    fn c_bar_1e300_displays_in_a_few_characters() {
        assert_eq!(display(1e300), "1e300");
        assert_eq!(display(2.0), "2");
        assert_eq!(display(0.35), "0.35");
        assert_eq!(display(4.949105421281557), "4.94911");
        assert_eq!(display(-1.2345678e-7), "-1.23457e-7");
        assert_eq!(display(123456789.0), "1.23457e8");
        for v in [1e300, -3.5e-250, 12345.678, 1.0 / 3.0] {
            assert!(display(v).len() <= 12, "{v}: {}", display(v));
            assert!(parse_display(&display(v)).is_some());
        }
        assert_eq!(parse_display("−2"), Some(-2.0));
    }
}
