//! Plot control shared by the heatmap and the phase portrait: when the bounds reset (new
//! axes or C_d), typed axis limits, "reset view", and the bounds an exported figure uses
//! (the ones on screen). Box zoom is egui_plot's (drag with the secondary button).

use egui_plot::PlotBounds;

use super::compute::{Analysis, PlotFrame};

/// Bounds bookkeeping of one plot.
#[derive(Debug, Default, Clone)]
pub struct PlotState {
    frame: Option<PlotFrame>,
    /// Bounds to apply on the next frame.
    apply: Option<PlotBounds>,
    /// The bounds shown last frame (interactive only).
    last: Option<PlotBounds>,
    /// The typed limits: x min, x max, y min, y max.
    typed: [f64; 4],
}

impl PlotState {
    /// The bounds the plot must be set to this frame, if any: `home` on the first frame and
    /// whenever the axes or C_d changed, typed limits or a reset once asked for; a figure
    /// uses the bounds on screen (or `home` where there was no screen).
    pub fn bounds(&mut self, an: &Analysis, home: PlotBounds, figure: bool) -> Option<PlotBounds> {
        if figure {
            let frame_same = self.frame == Some(PlotFrame::of(an));
            return Some(self.last.filter(|_| frame_same).unwrap_or(home));
        }
        if PlotFrame::of(an).replaces(&mut self.frame) {
            self.apply = Some(home);
        }
        self.apply.take()
    }

    /// Records the bounds drawn this frame.
    pub fn shown(&mut self, b: PlotBounds) {
        self.last = Some(b);
    }

    /// The bounds on screen, if drawn.
    pub fn last(&self) -> Option<PlotBounds> {
        self.last
    }

    /// Asks for bounds on the next frame.
    pub fn set(&mut self, b: PlotBounds) {
        self.apply = Some(b);
    }

    /// "axes…" (typed limits) and "reset view".
    pub fn controls_ui(&mut self, ui: &mut egui::Ui, home: PlotBounds) {
        let response = ui.menu_button("axes…", |ui| {
            ui.label("axis limits");
            egui::Grid::new("axis-limits").show(ui, |ui| {
                for (row, name) in ["x", "y"].into_iter().enumerate() {
                    ui.label(name);
                    let [lo, hi] = &mut self.typed[2 * row..2 * row + 2] else {
                        unreachable!("two limits per axis")
                    };
                    ui.add(egui::DragValue::new(lo).speed(0.01).prefix("from "));
                    ui.add(egui::DragValue::new(hi).speed(0.01).prefix("to "));
                    ui.end_row();
                }
            });
            let [x0, x1, y0, y1] = self.typed;
            let valid = x1 > x0 && y1 > y0 && self.typed.iter().all(|v| v.is_finite());
            if ui
                .add_enabled(valid, egui::Button::new("set limits"))
                .on_disabled_hover_text("each upper limit must exceed its lower limit")
                .clicked()
            {
                self.apply = Some(PlotBounds::from_min_max([x0, y0], [x1, y1]));
                ui.close();
            }
        });
        // Opening the menu starts from the bounds on screen.
        if response.response.clicked()
            && let Some(b) = self.last
        {
            self.typed = [b.min()[0], b.max()[0], b.min()[1], b.max()[1]];
        }
        if ui
            .button("reset view")
            .on_hover_text("back to C_d (drag: pan, wheel: zoom, right-drag: box zoom)")
            .clicked()
        {
            self.apply = Some(home);
        }
    }
}

/// The closed polyline of an axis-aligned rectangle.
pub fn rectangle(x: [f64; 2], y: [f64; 2]) -> Vec<[f64; 2]> {
    vec![
        [x[0], y[0]],
        [x[1], y[0]],
        [x[1], y[1]],
        [x[0], y[1]],
        [x[0], y[0]],
    ]
}
