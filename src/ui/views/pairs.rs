//! The pairs panel: lists, adds (typed x₀/y₀ or clicked), selects, hides, deletes and
//! exports the kept pairs ([`crate::jobs::pairs`]).

use std::sync::Arc;

use crate::core::model::system::System;
use crate::jobs::pairs::Pair;
use crate::ui::Model;
use crate::ui::colormap::colours;

/// What the pairs panel asks the playground to do.
#[derive(Debug, Clone, PartialEq)]
pub enum PairAction {
    /// Simulate and keep a new pair.
    Add {
        /// x₀.
        x0: Vec<f64>,
        /// y₀.
        y0: Vec<f64>,
        /// Backward in time.
        backward: bool,
    },
    /// Make a pair the one the time and decay plots show.
    Select(u32),
    /// Show or hide a pair in the plots.
    Toggle(u32),
    /// Delete a pair.
    Remove(u32),
    /// Save a pair's trajectories as CSV.
    ExportCsv(u32),
    /// The final time changed: simulate every pair again.
    Rerun,
}

/// The pair settings the playground keeps (the headless renderer sets them too).
pub struct PairSettings<'a> {
    /// Final time of every pair (s).
    pub t_end: &'a mut f64,
    /// y₀ − x₀ of a pair launched by a click, in the plotted plane.
    pub offset: &'a mut [f64; 2],
}

/// The pairs panel: typed starts (persisted) and the list.
#[derive(Default, serde::Deserialize, serde::Serialize)]
#[serde(default)]
pub struct PairsView {
    /// x₀ as typed, one field per state.
    pub x0: Vec<String>,
    /// y₀ as typed.
    pub y0: Vec<String>,
    /// Simulate new pairs backward in time.
    pub backward: bool,
}

impl PairsView {
    /// Draws the form (left) and the list (right); returns what the user asked for.
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        model: &Model,
        settings: PairSettings<'_>,
    ) -> Option<PairAction> {
        let sys = model.system.as_ref()?;
        let mut action = None;
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| {
                ui.strong("New pair");
                if let Some(a) = self.form_ui(ui, sys) {
                    action = Some(a);
                }
                ui.horizontal(|ui| {
                    if ui
                        .add(
                            crate::ui::text::short_drag(egui::DragValue::new(settings.t_end))
                                .speed(0.1)
                                .range(0.01..=1000.0)
                                .prefix("t_end: ")
                                .suffix(" s"),
                        )
                        .on_hover_text(
                            "how long every pair runs (the scenario's t_end); re-runs them",
                        )
                        .changed()
                    {
                        action = Some(PairAction::Rerun);
                    }
                    ui.label("click offset y₀ − x₀:");
                    ui.add(
                        crate::ui::text::short_drag(egui::DragValue::new(&mut settings.offset[0]))
                            .speed(0.05)
                            .prefix("Δ: "),
                    )
                    .on_hover_text(
                        "a click at x₀ starts y₀ this far away along the plot's first axis",
                    );
                    ui.add(
                        crate::ui::text::short_drag(egui::DragValue::new(&mut settings.offset[1]))
                            .speed(0.05)
                            .prefix("Δ: "),
                    )
                    .on_hover_text(
                        "a click at x₀ starts y₀ this far away along the plot's second axis",
                    );
                });
            });
            ui.separator();
            ui.vertical(|ui| {
                ui.strong("Trajectory pairs (the selected one is in the time and decay plots)");
                egui::ScrollArea::vertical()
                    .id_salt("pair-list")
                    .show(ui, |ui| {
                        for (k, p) in model.pairs.list.iter().enumerate() {
                            if let Some(a) = pair_row_ui(ui, model, k, p) {
                                action = Some(a);
                            }
                        }
                        if model.pairs.list.is_empty() {
                            ui.label("no pairs yet: click the phase portrait or type x₀ and y₀");
                        }
                    });
            });
        });
        action
    }

    fn form_ui(&mut self, ui: &mut egui::Ui, sys: &System) -> Option<PairAction> {
        let n = sys.n;
        if self.x0.len() != n || self.y0.len() != n {
            let pair = sys.scenario.pairs.first();
            let fill = |v: Option<&Vec<f64>>| -> Vec<String> {
                (0..n)
                    .map(|i| {
                        v.and_then(|v| v.get(i))
                            .map_or("0".into(), |x| crate::ui::number(*x))
                    })
                    .collect()
            };
            self.x0 = fill(pair.map(|p| &p.x0));
            self.y0 = fill(pair.map(|p| &p.y0));
        }
        let names = &sys.scenario.states;
        let mut parsed: [Vec<Option<f64>>; 2] = [Vec::new(), Vec::new()];
        egui::Grid::new("pair-form")
            .num_columns(n + 1)
            .show(ui, |ui| {
                ui.label("");
                for name in names {
                    ui.label(egui::RichText::new(name).small());
                }
                ui.end_row();
                for (row, (label, fields)) in [("x₀", &mut self.x0), ("y₀", &mut self.y0)]
                    .into_iter()
                    .enumerate()
                {
                    ui.label(label);
                    for (i, text) in fields.iter_mut().enumerate() {
                        let value = text.trim().parse::<f64>().ok().filter(|v| v.is_finite());
                        let mut edit = egui::TextEdit::singleline(text).desired_width(52.0);
                        if value.is_none() {
                            edit = edit.text_color(ui.visuals().error_fg_color);
                        }
                        let name = format!("{label}[{}]", names[i]);
                        let r = ui.add(edit).on_hover_text(format!(
                            "{} of the pair's {} start",
                            names[i],
                            if row == 0 { "first" } else { "second" }
                        ));
                        r.widget_info(|| {
                            egui::WidgetInfo::labeled(egui::Role::TextInput, true, &name)
                        });
                        parsed[row].push(value);
                    }
                    ui.end_row();
                }
            });
        ui.horizontal(|ui| {
            ui.checkbox(&mut self.backward, "backward in time")
                .on_hover_text("run the typed pair from t = 0 to −t_end instead of +t_end");
            let x0: Option<Vec<f64>> = parsed[0].iter().copied().collect();
            let y0: Option<Vec<f64>> = parsed[1].iter().copied().collect();
            let ready = x0.is_some() && y0.is_some();
            let add = ui
                .add_enabled(ready, egui::Button::new("Add pair"))
                .on_hover_text("simulate the pair x₀, y₀ and select it")
                .on_disabled_hover_text("every field must be a finite number");
            match (add.clicked(), x0, y0) {
                (true, Some(x0), Some(y0)) => Some(PairAction::Add {
                    x0,
                    y0,
                    backward: self.backward,
                }),
                _ => None,
            }
        })
        .inner
    }
}

/// One line of the list: select, show/hide, what it is, CSV, delete.
fn pair_row_ui(ui: &mut egui::Ui, model: &Model, k: usize, p: &Pair) -> Option<PairAction> {
    let r = &p.result;
    let current = model
        .system
        .as_ref()
        .is_some_and(|s| Arc::ptr_eq(s, &r.system));
    let (cx, cy) = colours(k);
    ui.horizontal(|ui| {
        let mut action = None;
        let selected = model.pairs.selected == Some(p.id);
        if ui
            .radio(selected, "")
            .on_hover_text("show this pair in the time and decay plots")
            .clicked()
        {
            action = Some(PairAction::Select(p.id));
        }
        let mut visible = p.visible;
        if ui
            .checkbox(&mut visible, "")
            .on_hover_text("draw this pair")
            .changed()
        {
            action = Some(PairAction::Toggle(p.id));
        }
        let fmt = |v: &[f64]| {
            v.iter()
                .map(|x| crate::ui::number(*x))
                .collect::<Vec<_>>()
                .join(", ")
        };
        ui.colored_label(cx, format!("x₀ = ({})", fmt(&r.starts[0])));
        ui.colored_label(cy, format!("y₀ = ({})", fmt(&r.starts[1])));
        if r.backward {
            ui.label("backward");
        }
        if !current {
            ui.colored_label(ui.visuals().warn_fg_color, "updating…");
        }
        if ui
            .small_button("CSV")
            .on_hover_text("save x(t), u(t), H(t) as CSV")
            .clicked()
        {
            action = Some(PairAction::ExportCsv(p.id));
        }
        if ui
            .small_button("delete")
            .on_hover_text("remove this pair")
            .clicked()
        {
            action = Some(PairAction::Remove(p.id));
        }
        action
    })
    .inner
}
