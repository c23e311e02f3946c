//! The diverging colour map for μ + c_bar: blue where the measure is below −c_bar (contracting at
//! the desired rate), white at −c_bar, red above; magenta for undefined points.

use egui::Color32;

/// Colour of undefined (NaN/inf) points.
pub const UNDEFINED: Color32 = Color32::from_rgb(255, 0, 255);

/// Colour for a value v = μ + c_bar with symmetric scale s > 0.
pub fn diverging(v: f64, s: f64) -> Color32 {
    if !v.is_finite() {
        return UNDEFINED;
    }
    let t = (v / s.max(1e-300)).clamp(-1.0, 1.0) as f32;
    // Endpoints: deep blue (33, 102, 172) and deep red (178, 24, 43), white in between.
    let (r, g, b) = if t < 0.0 {
        let a = -t;
        (
            lerp(247.0, 33.0, a),
            lerp(247.0, 102.0, a),
            lerp(247.0, 172.0, a),
        )
    } else {
        (
            lerp(247.0, 178.0, t),
            lerp(247.0, 24.0, t),
            lerp(247.0, 43.0, t),
        )
    };
    Color32::from_rgb(r as u8, g as u8, b as u8)
}

fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + (b - a) * t.powf(0.8)
}

/// A symmetric scale for a set of values: the 98th percentile of |v| (robust to outliers).
pub fn scale_for(values: &[f64]) -> f64 {
    let mut a: Vec<f64> = values
        .iter()
        .filter(|v| v.is_finite())
        .map(|v| v.abs())
        .collect();
    if a.is_empty() {
        return 1.0;
    }
    let k = ((a.len() as f64 * 0.98) as usize).min(a.len() - 1);
    let (_, v, _) = a.select_nth_unstable_by(k, f64::total_cmp);
    if *v > 0.0 { *v } else { 1.0 }
}

/// The colours of the pair at a list position: (x, y).
pub fn colours(index: usize) -> (Color32, Color32) {
    const PALETTE: [(Color32, Color32); 4] = [
        (
            Color32::from_rgb(20, 90, 200),
            Color32::from_rgb(200, 60, 20),
        ),
        (
            Color32::from_rgb(0, 140, 140),
            Color32::from_rgb(190, 0, 140),
        ),
        (
            Color32::from_rgb(90, 60, 190),
            Color32::from_rgb(170, 120, 0),
        ),
        (
            Color32::from_rgb(40, 140, 40),
            Color32::from_rgb(140, 70, 40),
        ),
    ];
    PALETTE[index % PALETTE.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_is_visible_at_a_glance() {
        let neg = diverging(-1.0, 1.0);
        let pos = diverging(1.0, 1.0);
        assert!(neg.b() > neg.r(), "contracting side is blue");
        assert!(pos.r() > pos.b(), "non-contracting side is red");
        assert_eq!(diverging(f64::NAN, 1.0), UNDEFINED);
    }
}
