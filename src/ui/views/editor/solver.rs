//! The solver settings of the pairs: the Runge–Kutta pair, what a trajectory does on Σ
//! (Filippov sliding or a boundary layer), the tolerances, the output spacing and the final
//! time. Edits are adopted like the others (undoable) and written to `[simulation]` and
//! the pairs' `t_end`.

use crate::core::model::scenario::IntegratorKind;

use super::SystemEditor;

/// A number typed in a field: the text is kept while the field has the keyboard, the value
/// changes when it reads as a finite number (a field that does not read is tinted).
/// Returns whether the value changed.
pub(super) fn number_field(ui: &mut egui::Ui, label: &str, value: &mut f64, hint: &str) -> bool {
    let id = ui.scope_id().with(("number field", label));
    let mut text = ui
        .data(|d| d.get_temp::<String>(id))
        .unwrap_or_else(|| crate::ui::number(*value));
    let parsed = text.trim().parse::<f64>().ok().filter(|v| v.is_finite());
    let mut changed = false;
    ui.horizontal(|ui| {
        let l = ui.label(label);
        let mut edit = egui::TextEdit::singleline(&mut text).desired_width(90.0);
        if parsed.is_none() {
            edit = edit.background_color(ui.visuals().error_fg_color.gamma_multiply(0.15));
        }
        let r = ui.add(edit).labelled_by(l.id).on_hover_text(hint);
        if r.changed()
            && let Some(v) = text.trim().parse::<f64>().ok().filter(|v| v.is_finite())
            && v != *value
        {
            *value = v;
            changed = true;
        }
        if r.has_focus() {
            ui.data_mut(|d| d.insert_temp(id, text.clone()));
        } else {
            ui.data_mut(|d| d.remove::<String>(id));
        }
    });
    changed
}

impl SystemEditor {
    /// The solver section; returns whether anything changed.
    pub(super) fn solver_ui(&mut self, ui: &mut egui::Ui) -> bool {
        let mut changed = false;
        ui.label("Solver (the pairs)");
        ui.horizontal(|ui| {
            let before = self.simulation.integrator;
            egui::ComboBox::from_label("integrator")
                .selected_text(integrator_name(before))
                .show_ui(ui, |ui| {
                    for kind in [IntegratorKind::Dop853, IntegratorKind::Dopri5] {
                        ui.selectable_value(
                            &mut self.simulation.integrator,
                            kind,
                            integrator_name(kind),
                        );
                    }
                })
                .response
                .on_hover_text(
                    "the embedded Runge–Kutta pair: DOP853 (8th order) or DOPRI5 (5th order)",
                );
            changed |= before != self.simulation.integrator;
        });
        ui.horizontal(|ui| {
            let mut sliding = self.simulation.eps.is_none();
            let before = sliding;
            egui::ComboBox::from_label("on Σ")
                .selected_text(if sliding {
                    "Filippov sliding"
                } else {
                    "boundary layer"
                })
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut sliding, true, "Filippov sliding");
                    ui.selectable_value(&mut sliding, false, "boundary layer");
                })
                .response
                .on_hover_text(
                    "Filippov: a trajectory slides along Σ where both sides push into it; \
                     boundary layer: the regularised system, u blended across |H| < ε",
                );
            if sliding != before {
                self.simulation.eps = if sliding { None } else { Some(0.01) };
                changed = true;
            }
        });
        if let Some(eps) = &mut self.simulation.eps {
            changed |= number_field(ui, "ε", eps, "the half-width of the boundary layer |H| < ε");
        }
        changed |= number_field(
            ui,
            "rtol",
            &mut self.simulation.rtol,
            "relative tolerance of each step",
        );
        changed |= number_field(
            ui,
            "atol",
            &mut self.simulation.atol,
            "absolute tolerance of each step",
        );
        changed |= number_field(
            ui,
            "dt",
            &mut self.simulation.dt,
            "the spacing of the output samples (s)",
        );
        changed |= number_field(
            ui,
            "t_end",
            &mut self.t_end,
            "the final time of every pair (s)",
        );
        changed
    }
}

fn integrator_name(kind: IntegratorKind) -> &'static str {
    match kind {
        IntegratorKind::Dop853 => "DOP853",
        IntegratorKind::Dopri5 => "DOPRI5",
    }
}
