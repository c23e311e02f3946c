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
    // Endpoints: deep blue (33, 102, 172) and deep red (178, 24, 43), white in between;
    // the eased weight |t|^0.8 once per pixel (a map has 10⁵–10⁶ of them).
    let w = t.abs().powf(0.8);
    let (r, g, b) = if t < 0.0 {
        (
            lerp(247.0, 33.0, w),
            lerp(247.0, 102.0, w),
            lerp(247.0, 172.0, w),
        )
    } else {
        (
            lerp(247.0, 178.0, w),
            lerp(247.0, 24.0, w),
            lerp(247.0, 43.0, w),
        )
    };
    Color32::from_rgb(r as u8, g as u8, b as u8)
}

/// [`diverging`] for one scale as a table of 2049 colours over t = v/s in [−1, 1]: a map
/// of 10⁵–10⁶ points is coloured with one division and a lookup per point (the colours
/// at the table's nodes are exact, between them within a quarter of an 8-bit level but
/// within half a step of the eased ramp near t = 0).
pub struct DivergingTable {
    inv_scale: f64,
    colours: Vec<Color32>,
}

impl DivergingTable {
    const HALF: usize = 1024;

    /// The table for scale `s`.
    pub fn new(s: f64) -> Self {
        let s = s.max(1e-300);
        let colours = (0..=2 * Self::HALF)
            .map(|k| diverging((k as f64 / Self::HALF as f64 - 1.0) * s, s))
            .collect();
        Self {
            inv_scale: 1.0 / s,
            colours,
        }
    }

    /// The colour of `v`.
    #[inline]
    pub fn colour(&self, v: f64) -> Color32 {
        if !v.is_finite() {
            return UNDEFINED;
        }
        let t = (v * self.inv_scale).clamp(-1.0, 1.0);
        self.colours[((t + 1.0) * Self::HALF as f64).round() as usize]
    }
}

/// From `a` to `b` by the weight `w` in [0, 1].
fn lerp(a: f32, b: f32, w: f32) -> f32 {
    a + (b - a) * w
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

/// The colours of the pair at a list position: (x, y), distinct for every pair the list
/// keeps ([`crate::jobs::pairs::Pairs::MAX`]).
pub fn colours(index: usize) -> (Color32, Color32) {
    const PALETTE: [(Color32, Color32); 12] = [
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
        (
            Color32::from_rgb(90, 50, 10),
            Color32::from_rgb(60, 160, 220),
        ),
        (
            Color32::from_rgb(200, 30, 80),
            Color32::from_rgb(30, 170, 90),
        ),
        (
            Color32::from_rgb(100, 130, 160),
            Color32::from_rgb(150, 90, 230),
        ),
        (
            Color32::from_rgb(20, 50, 120),
            Color32::from_rgb(240, 130, 50),
        ),
        (
            Color32::from_rgb(120, 20, 120),
            Color32::from_rgb(110, 180, 40),
        ),
        (
            Color32::from_rgb(0, 100, 70),
            Color32::from_rgb(230, 90, 140),
        ),
        (
            Color32::from_rgb(70, 40, 150),
            Color32::from_rgb(210, 160, 0),
        ),
        (
            Color32::from_rgb(160, 40, 30),
            Color32::from_rgb(40, 120, 210),
        ),
    ];
    PALETTE[index % PALETTE.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_matches_the_ramp_within_a_level_and_at_its_nodes() {
        for s in [1e-3, 0.7, 3.0, 250.0] {
            let table = DivergingTable::new(s);
            for k in 0..=20_000 {
                let v = (k as f64 / 10_000.0 - 1.0) * 1.2 * s;
                let (a, b) = (table.colour(v), diverging(v, s));
                let gap = [
                    a.r().abs_diff(b.r()),
                    a.g().abs_diff(b.g()),
                    a.b().abs_diff(b.b()),
                ];
                // The ramp is eased (|t|^0.8, steep near 0): one table step there moves a
                // channel by at most 4 levels; everywhere else by at most 1.
                let near_zero = (v / s).abs() < 0.02;
                assert!(
                    gap.iter().all(|&g| g <= if near_zero { 4 } else { 1 }),
                    "{v} {s}: {a:?} vs {b:?}"
                );
            }
            assert_eq!(table.colour(0.0), diverging(0.0, s));
            assert_eq!(table.colour(s), diverging(s, s));
            assert_eq!(table.colour(-5.0 * s), diverging(-s, s));
            assert_eq!(table.colour(f64::NAN), UNDEFINED);
        }
    }

    #[test]
    fn pair_colours_never_recycle_within_the_kept_pairs() {
        let all: Vec<Color32> = (0..crate::jobs::pairs::Pairs::MAX)
            .flat_map(|k| {
                let (x, y) = colours(k);
                [x, y]
            })
            .collect();
        for (i, a) in all.iter().enumerate() {
            for b in &all[i + 1..] {
                let d = [
                    a.r().abs_diff(b.r()),
                    a.g().abs_diff(b.g()),
                    a.b().abs_diff(b.b()),
                ];
                let sum: u32 = d.iter().map(|&v| v as u32).sum();
                assert!(sum >= 60, "{a:?} and {b:?} are too alike");
            }
        }
    }

    #[test]
    fn sign_is_visible_at_a_glance() {
        let neg = diverging(-1.0, 1.0);
        let pos = diverging(1.0, 1.0);
        assert!(neg.b() > neg.r(), "contracting side is blue");
        assert!(pos.r() > pos.b(), "non-contracting side is red");
        assert_eq!(diverging(f64::NAN, 1.0), UNDEFINED);
    }
}
