//! The colour bar beside the plot: μ + c̄ in the diverging map with −c̄ marked, or the two
//! regions.

use crate::ui::colormap::{UNDEFINED, diverging};

use super::colour::two_colour;

/// The colour bar's width beside the plot (points).
pub(super) const BAR_WIDTH: f32 = 104.0;

/// A vertical colour bar for v = μ + c_bar ∈ [−s, s] (labelled in μ) with the −c_bar level
/// (v = 0) marked; in two-colour mode, the two regions.
pub(super) fn colour_bar_ui(
    ui: &mut egui::Ui,
    scale: f64,
    c_bar: f64,
    two: bool,
    width: f32,
    height: f32,
) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(width, height), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    let text_color = ui.visuals().text_color();
    let font = egui::FontId::proportional(11.0);
    let text = |pos: egui::Pos2, s: String| {
        painter.text(pos, egui::Align2::LEFT_CENTER, s, font.clone(), text_color);
    };
    let bar = egui::Rect::from_min_max(
        rect.min + egui::vec2(4.0, 20.0),
        egui::pos2(rect.min.x + 20.0, rect.max.y - 36.0),
    );
    let steps = 64;
    for k in 0..steps {
        let t0 = k as f32 / steps as f32;
        let t1 = (k + 1) as f32 / steps as f32;
        let v = scale * (1.0 - 2.0 * (t0 as f64 + 0.5 / steps as f64));
        let r = egui::Rect::from_min_max(
            egui::pos2(bar.min.x, bar.min.y + t0 * bar.height()),
            egui::pos2(bar.max.x, bar.min.y + t1 * bar.height()),
        );
        painter.rect_filled(
            r,
            0.0,
            if two {
                two_colour(v)
            } else {
                diverging(v, scale)
            },
        );
    }
    painter.rect_stroke(
        bar,
        0.0,
        egui::Stroke::new(1.0, text_color),
        egui::StrokeKind::Outside,
    );
    let label = |v: f64| crate::ui::number_short(v - c_bar);
    text(
        egui::pos2(rect.min.x + 2.0, rect.min.y + 8.0),
        "μ  (red above)".into(),
    );
    if two {
        text(
            egui::pos2(bar.max.x + 3.0, bar.min.y + 0.25 * bar.height()),
            "S⁺".into(),
        );
        text(
            egui::pos2(bar.max.x + 3.0, bar.min.y + 0.75 * bar.height()),
            "S⁻".into(),
        );
    } else {
        text(egui::pos2(bar.max.x + 3.0, bar.min.y), label(scale));
        text(egui::pos2(bar.max.x + 3.0, bar.max.y), label(-scale));
    }
    let mid = bar.center().y;
    painter.line_segment(
        [
            egui::pos2(bar.min.x - 3.0, mid),
            egui::pos2(bar.max.x + 3.0, mid),
        ],
        egui::Stroke::new(2.0, text_color),
    );
    text(
        egui::pos2(bar.max.x + 3.0, mid),
        format!("−c_bar\n= {}", crate::ui::number_short(-c_bar)),
    );
    text(
        egui::pos2(rect.min.x + 2.0, bar.max.y + 12.0),
        "blue below".into(),
    );
    painter.rect_filled(
        egui::Rect::from_min_size(
            egui::pos2(rect.min.x + 4.0, bar.max.y + 22.0),
            egui::vec2(10.0, 10.0),
        ),
        0.0,
        UNDEFINED,
    );
    text(
        egui::pos2(rect.min.x + 17.0, bar.max.y + 27.0),
        "undefined".into(),
    );
}
