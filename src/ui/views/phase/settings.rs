//! The portrait's second row of controls (what a click launches, the direction field, the
//! separatrices) and what the legend and the readout say of a pair's direction in time.

use super::PhaseView;
use super::field::ArrowLength;
use crate::jobs::pairs::Direction;

impl PhaseView {
    /// The second row of controls: what a click launches, the direction field, the
    /// separatrices.
    pub(super) fn settings_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.label("click launches a pair");
            egui::ComboBox::from_id_salt("phase-launch")
                .selected_text(self.launch.label())
                .show_ui(ui, |ui| {
                    for d in Direction::ALL {
                        ui.selectable_value(&mut self.launch, d, d.label());
                    }
                })
                .response
                .on_hover_text(
                    "which way in time a click in the portrait simulates its pair: \
                     both ways draws one curve through the clicked point",
                )
                .widget_info(|| {
                    egui::WidgetInfo::labeled(egui::Role::ComboBox, true, "click launches")
                });
            ui.separator();
            ui.add(
                egui::DragValue::new(&mut self.arrows)
                    .range(0..=60)
                    .prefix("arrows: "),
            )
            .on_hover_text("how many direction-field arrows along each axis (0: none)");
            egui::ComboBox::from_id_salt("phase-arrow-length")
                .selected_text(self.arrow_length.label())
                .show_ui(ui, |ui| {
                    for m in ArrowLength::ALL {
                        ui.selectable_value(&mut self.arrow_length, m, m.label());
                    }
                })
                .response
                .on_hover_text(
                    "uniform: every arrow alike, the direction only; scaled by |f|: \
                     arrow length proportional to the speed",
                );
            ui.checkbox(&mut self.streamlines, "streamlines")
                .on_hover_text("draw short curves integrated along the field from a grid of seeds");
            ui.checkbox(&mut self.separatrices, "separatrices")
                .on_hover_text(
                    "draw each saddle's stable manifold (integrated backward in time) and \
                 unstable manifold (forward), dashed",
                );
        });
    }
}

/// The legend names of a pair's two trajectories at a list position, saying which way in
/// time they run (nothing for forward only).
pub(super) fn pair_names(k: usize, direction: Direction) -> [String; 2] {
    let tag = if k == 0 {
        String::new()
    } else {
        format!(" #{}", k + 1)
    };
    let way = match direction {
        Direction::Forward => "",
        Direction::Backward => ", backward",
        Direction::Both => ", forward and backward",
    };
    [format!("x(t){tag}{way}"), format!("y(t){tag}{way}")]
}

/// Why the selected pair stopped (each way, for a pair launched both ways).
pub(super) fn selected_text(pr: &crate::ui::PairResult) -> String {
    match &pr.reverse {
        None => format!(
            "selected pair: x: {} · y: {}",
            pr.x.termination.message, pr.y.termination.message
        ),
        Some([bx, by]) => format!(
            "selected pair, forward and backward in time: x: {}; {} · y: {}; {}",
            pr.x.termination.message,
            bx.termination.message,
            pr.y.termination.message,
            by.termination.message
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_legend_says_which_way_in_time_a_pair_runs() {
        assert_eq!(pair_names(0, Direction::Forward), ["x(t)", "y(t)"]);
        assert_eq!(
            pair_names(2, Direction::Backward),
            ["x(t) #3, backward", "y(t) #3, backward"]
        );
        assert_eq!(
            pair_names(0, Direction::Both),
            ["x(t), forward and backward", "y(t), forward and backward"]
        );
    }
}
