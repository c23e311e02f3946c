//! The drawing helpers every view shares: [`ink`] (lines that read on the theme's
//! background), [`stale_marker`] (a panel whose results are for an older system) and
//! [`working`] (a busy mark that asks for no frames itself).

use std::sync::Arc;

use super::Model;
use crate::core::model::system::System;

/// The colour of lines and markers that must read on the background (Σ, equilibria,
/// crossings): black on the light theme, white on the dark one.
pub fn ink(visuals: &egui::Visuals) -> egui::Color32 {
    if visuals.dark_mode {
        egui::Color32::WHITE
    } else {
        egui::Color32::BLACK
    }
}

/// Marks a view whose results are for an older system than the one in the editor (its
/// analysis is still running): "updating…", so that no stale panel passes for current.
pub fn stale_marker(ui: &mut egui::Ui, model: &Model, shown: &Arc<System>) {
    let current = model.system.as_ref().is_some_and(|s| Arc::ptr_eq(s, shown));
    if !current {
        ui.colored_label(
            ui.visuals().warn_fg_color,
            "updating… (this panel still shows the previous system)",
        );
    }
}

/// A busy indicator (egui's spinner's arc) that asks for no frames itself: the playground's
/// repaint policy does (every frame while work advances here or on threads, a few a second
/// while only workers compute and their replies wake the page).
pub fn working(ui: &mut egui::Ui) {
    let size = ui.style().spacing.interact_size.y;
    let (rect, response) = ui.allocate_exact_size(egui::vec2(size, size), egui::Sense::hover());
    response.widget_info(|| egui::WidgetInfo::new(egui::accesskit::Role::ProgressIndicator));
    if !ui.is_rect_visible(rect) {
        return;
    }
    let colour = ui.visuals().strong_text_color();
    let radius = rect.height() * 0.5 - 2.0;
    let n_points = (radius.round() as u32).clamp(8, 128);
    let time = ui.input(|i| i.time);
    let start = time * std::f64::consts::TAU;
    let end = start + 240f64.to_radians() * time.sin();
    let points: Vec<egui::Pos2> = (0..n_points)
        .map(|i| {
            let angle = start + (end - start) * i as f64 / n_points as f64;
            let (sin, cos) = angle.sin_cos();
            rect.center() + radius * egui::vec2(cos as f32, sin as f32)
        })
        .collect();
    ui.painter()
        .add(egui::Shape::line(points, egui::Stroke::new(3.0, colour)));
}
