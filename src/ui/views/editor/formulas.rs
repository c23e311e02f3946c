//! The system as formulas: f, g, u± and H typeset ([`crate::ui::typeset`]) as they read on
//! paper, each from its parsed expression (a field that does not parse is left out: its
//! error is under it), and the symbolic Jacobians.

use super::{SystemEditor, split_names};
use crate::core::model::system::{Loop, System};
use crate::ui::typeset::{self, Script, Typeset};

/// `base` with `sub` lowered and `sup` raised (`f₁`, `g₁₂`, `u⁺`).
fn symbol(base: &str, sub: &str, sup: &str) -> Typeset {
    let mut t = Typeset::default().then(base);
    if !sub.is_empty() {
        t.runs.push(typeset::Run {
            text: sub.into(),
            script: Script::Sub,
        });
    }
    if !sup.is_empty() {
        t.runs.push(typeset::Run {
            text: sup.into(),
            script: Script::Sup,
        });
    }
    t
}

impl SystemEditor {
    /// Every formula of the editor as `symbol = expression`, in the order of the fields.
    pub fn formulas(&self) -> Vec<Typeset> {
        let inputs = split_names(&self.inputs);
        let mut out = Vec::new();
        let mut row = |lhs: Typeset, src: &str| {
            if let Ok(rhs) = typeset::expression(src) {
                out.push(lhs.then(" = ").and(rhs));
            }
        };
        for (i, f) in self.f.iter().enumerate() {
            row(symbol("f", &(i + 1).to_string(), ""), f);
        }
        let m = self.g.first().map_or(0, Vec::len);
        for (i, g_row) in self.g.iter().enumerate() {
            for (j, g) in g_row.iter().enumerate() {
                let sub = if m == 1 {
                    format!("{}", i + 1)
                } else {
                    format!("{}{}", i + 1, j + 1)
                };
                row(symbol("g", &sub, ""), g);
            }
        }
        for (k, (up, um)) in self.u_plus.iter().zip(&self.u_minus).enumerate() {
            let u = inputs.get(k).map_or("u", String::as_str);
            let lhs = |sign: &str| {
                let mut t = typeset::name(u);
                t.runs.push(typeset::Run {
                    text: sign.into(),
                    script: Script::Sup,
                });
                t
            };
            row(lhs("+"), up);
            row(lhs("-"), um);
        }
        if !self.auto_switching {
            row(Typeset::default().then("H"), &self.switching);
        }
        out
    }

    /// The formulas, typeset, behind a checkbox.
    pub(super) fn formulas_ui(&mut self, ui: &mut egui::Ui) {
        ui.checkbox(&mut self.show_formulas, "typeset")
            .on_hover_text("shows f, g, u⁺, u⁻ and H as they read on paper");
        if !self.show_formulas {
            return;
        }
        let size = ui.style().text_styles[&egui::TextStyle::Body].size + 1.0;
        let color = ui.visuals().strong_text_color();
        egui::Frame::group(ui.style()).show(ui, |ui| {
            ui.set_width(ui.available_width());
            for t in self.formulas() {
                ui.label(t.layout_job(size, color));
            }
        });
    }
}

impl SystemEditor {
    /// The three Jacobians, symbolic, behind a checkbox.
    pub(super) fn jacobians_ui(&mut self, ui: &mut egui::Ui, sys: &System) {
        ui.separator();
        ui.checkbox(&mut self.show_jacobians, "show Jacobians")
            .on_hover_text("the Jacobians of the open loop and of both closed loops, symbolic");
        if self.show_jacobians {
            jacobian_ui(ui, "∂f/∂x", &sys.jacobian_text(Loop::Open));
            jacobian_ui(ui, "∂F⁺/∂x", &sys.jacobian_text(Loop::Plus));
            jacobian_ui(ui, "∂F⁻/∂x", &sys.jacobian_text(Loop::Minus));
        }
    }
}

fn jacobian_ui(ui: &mut egui::Ui, title: &str, m: &[Vec<String>]) {
    ui.label(egui::RichText::new(title).strong());
    // Columns aligned and spaced, so that entries of neighbouring columns never run together;
    // scrolled sideways, so that a long law (a 15-term u⁺ in 4 states) never widens the panel
    // over the views.
    egui::ScrollArea::horizontal()
        .id_salt(title)
        .show(ui, |ui| {
            egui::Grid::new(title)
                .striped(true)
                .spacing([18.0, 3.0])
                .min_col_width(36.0)
                .show(ui, |ui| {
                    for row in m {
                        for e in row {
                            ui.monospace(e);
                        }
                        ui.end_row();
                    }
                });
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn example_1_reads_as_on_paper() {
        let texts: Vec<String> = SystemEditor::default()
            .formulas()
            .iter()
            .map(Typeset::text)
            .collect();
        assert_eq!(
            texts,
            [
                "f₁ = −4x₁",
                "f₂ = x₂² − 6x₂",
                "g₁ = 1",
                "g₂ = 2",
                "u⁺ = −10x₂",
                "u⁻ = 0"
            ]
        );
    }
}
