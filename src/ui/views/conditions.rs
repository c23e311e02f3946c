//! The conditions panel: the three conditions of Theorem 3 over C_d (pass/fail, worst value,
//! worst point with a jump to the heatmap), the rate c, and the control effort of the
//! switched law against a continuous one.

use crate::core::analysis::ConditionResult;
use crate::ui::{Model, PairResult};

/// Conditions-panel settings.
#[derive(Default, serde::Deserialize, serde::Serialize)]
#[serde(default)]
pub struct ConditionsView {}

const TITLES: [&str; 3] = [
    "μ(∂F⁺/∂x) ≤ −c_bar on S⁺ and Σ",
    "μ(∂F⁻/∂x) ≤ −c_bar on S⁻ and Σ",
    "μ(g(u⁺ − u⁻)∇Hᵀ) = 0 on Σ",
];

impl ConditionsView {
    /// Draws the panel; returns a worst point to jump to when the user asks.
    pub fn ui(&self, ui: &mut egui::Ui, model: &Model) -> Option<Vec<f64>> {
        ui.heading("Theorem 3 on C_d");
        let running = model.checking();
        if let Some(progress) = running {
            ui.horizontal(|ui| {
                crate::ui::working(ui);
                match progress {
                    Some(p) => ui.label(format!("checking C_d… {:.0}%", 100.0 * p)),
                    None => ui.label("checking C_d…"),
                };
            });
        }
        let Some(checked) = &model.conditions else {
            return None;
        };
        crate::ui::stale_marker(ui, model, &checked.system);
        let r = &checked.report;
        let ok = egui::Color32::from_rgb(0, 140, 60);
        let bad = ui.visuals().error_fg_color;
        let verdict = if r.holds {
            ("all three conditions hold", ok)
        } else {
            ("a condition fails", bad)
        };
        ui.colored_label(verdict.1, egui::RichText::new(verdict.0).strong());
        ui.label(format!(
            "μ{} · c_bar = {} · sampled {}/axis · {} Σ points{}",
            match r.norm {
                crate::core::model::measure::NormKind::Inf => "∞",
                other => other.as_str(),
            },
            crate::ui::text::display(r.c_bar),
            r.grid,
            r.sigma_points,
            if r.parameter_samples > 0 {
                let worst: Vec<String> = r
                    .conditions
                    .iter()
                    .filter(|c| !c.holds)
                    .filter_map(|c| c.worst_params.as_ref())
                    .flat_map(|p| {
                        p.iter()
                            .map(|(k, v)| format!("{k} = {}", crate::ui::number_short(*v)))
                    })
                    .collect();
                format!(
                    " · at {} parameter samples of P (corners, centre, nominal, {} per axis){}",
                    r.parameter_samples,
                    crate::core::analysis::SAMPLES_PER_AXIS,
                    if worst.is_empty() {
                        String::new()
                    } else {
                        format!(" · fails at {}", worst.join(", "))
                    }
                )
            } else {
                String::new()
            }
        ));
        let mut jump = None;
        for (c, title) in r.conditions.iter().zip(TITLES) {
            ui.separator();
            jump = condition_ui(ui, c, title, (ok, bad)).or(jump);
        }
        ui.separator();
        match r.rate {
            Some(c) => ui.label(format!(
                "rate c = min(c₁, c₂) = {}",
                crate::ui::number_short(c)
            )),
            None => ui.label("rate: no points"),
        };
        if r.singular_sigma_points > 0 {
            ui.colored_label(
                bad,
                crate::ui::plain(&format!(
                    "FAIL: ∇H vanishes at {} Σ point(s), first at {}: 0 is not a regular value of H, the theorem does not apply",
                    r.singular_sigma_points,
                    crate::ui::point(r.singular_at.as_deref().unwrap_or_default())
                )),
            );
        }
        for d in &r.discontinuities {
            ui.colored_label(bad, crate::ui::plain(&format!("FAIL: {d}")));
        }
        if r.ambiguous_branch_points > 0 {
            ui.label(format!(
                "{} Σ points where the measure has two active branches (∇H one-sided)",
                r.ambiguous_branch_points
            ));
        }
        if let Some(p) = model.pair() {
            effort_ui(ui, model, p);
        }
        jump
    }
}

/// One condition: PASS/FAIL, its worst value and where, its undefined points; returns the
/// worst point when the user asks to be shown it.
fn condition_ui(
    ui: &mut egui::Ui,
    c: &ConditionResult,
    title: &str,
    (ok, bad): (egui::Color32, egui::Color32),
) -> Option<Vec<f64>> {
    let mut jump = None;
    ui.horizontal(|ui| {
        let (mark, color) = if c.holds { ("PASS", ok) } else { ("FAIL", bad) };
        ui.colored_label(
            color,
            egui::RichText::new(format!("{mark} condition {}", c.id)).strong(),
        );
    });
    ui.label(title);
    match c.worst {
        Some(w) => {
            let text = if c.id == 3 {
                format!(
                    "largest |μ| {w:?} (limit 0, relative to the jump's size) over {} points",
                    c.points
                )
            } else {
                format!(
                    "worst μ {} (limit {}) over {} points",
                    crate::ui::number_short(w),
                    crate::ui::number(c.limit),
                    c.points
                )
            };
            ui.label(text);
        }
        None => {
            ui.label("no point of C_d in this set");
        }
    }
    if let Some(at) = &c.at {
        let txt = at
            .iter()
            .map(|v| crate::ui::number_short(*v))
            .collect::<Vec<_>>()
            .join(", ");
        if ui
            .button(format!("worst at ({txt}) → show"))
            .on_hover_text("centre the heatmap on the worst point")
            .clicked()
        {
            jump = Some(at.clone());
        }
    }
    if c.undefined > 0 {
        ui.colored_label(
            bad,
            crate::ui::undefined_points(c.undefined, c.undefined_at.as_deref()),
        );
    }
    jump
}

/// The control effort of the selected pair's x(t), switched and continuous.
fn effort_ui(ui: &mut egui::Ui, model: &Model, p: &PairResult) {
    ui.separator();
    ui.strong("Control effort ∫|u|² dt of x(t)");
    let cont_name = if model
        .system
        .as_ref()
        .is_some_and(|s| s.has_continuous_law())
    {
        "continuous û"
    } else {
        "u+ everywhere"
    };
    ui.label(format!(
        "switched: {}",
        crate::ui::number_short(p.effort_switched)
    ));
    ui.label(format!(
        "{cont_name}: {}",
        crate::ui::number_short(p.effort_continuous)
    ));
    if p.effort_continuous > 0.0 {
        ui.label(format!(
            "switched / continuous = {}",
            crate::ui::number_short(p.effort_switched / p.effort_continuous)
        ));
    }
}
