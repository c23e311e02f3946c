//! A ranged parameter on its slider: the slider's range widened to hold the uncertainty
//! range, and the range shaded over the slider's track.

/// A parameter's slider range: around its value, widened to hold its uncertainty range.
pub(super) fn slider_range(v: f64, uncertainty: Option<[f64; 2]>) -> [f64; 2] {
    let [lo, hi] = if v == 0.0 {
        [-1.0, 1.0]
    } else {
        [v.min(0.0) - v.abs(), v.max(0.0) + 2.0 * v.abs()]
    };
    match uncertainty {
        Some([a, b]) => {
            let pad = 0.25 * (b - a);
            [lo.min(a - pad), hi.max(b + pad)]
        }
        None => [lo, hi],
    }
}

/// Paints the uncertainty range `r` over the track of the slider at `rect` (its left part:
/// egui's slider is `slider_width` wide, its handle's centre inset by a radius of
/// height / 2.5 at either end) that spans `range`.
pub(super) fn uncertainty_band(ui: &egui::Ui, rect: egui::Rect, range: [f64; 2], r: [f64; 2]) {
    let h = ui
        .text_style_height(&egui::TextStyle::Body)
        .max(ui.spacing().interact_size.y);
    let inset = h / 2.5;
    let (left, right) = (
        rect.left() + inset,
        rect.left() + ui.spacing().slider_width - inset,
    );
    let at = |v: f64| {
        let t = ((v - range[0]) / (range[1] - range[0])).clamp(0.0, 1.0) as f32;
        left + t * (right - left)
    };
    let y = rect.top() + 0.5 * h;
    let band = egui::Rect::from_min_max(
        egui::pos2(at(r[0]), y - 4.0),
        egui::pos2(at(r[1]).max(at(r[0]) + 2.0), y + 4.0),
    );
    ui.painter().rect_filled(
        band,
        2.0,
        egui::Color32::from_rgba_unmultiplied(230, 150, 20, 110),
    );
}
