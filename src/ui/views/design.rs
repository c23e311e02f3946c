//! The design assistant panel: synthesize u⁺ by LP from a basis, and certify the three
//! conditions on all of C_d by interval branch-and-bound (the boxes are drawn on the heatmap).

use crate::core::design::synthesis::Objective;
use crate::core::verify::certify::{Certificate, Verdict};
use crate::jobs::Background;
use crate::ui::{DesignState, Model, plain};

/// Design-panel settings (persisted).
#[derive(Debug, Clone, serde::Deserialize, serde::Serialize)]
#[serde(default)]
pub struct DesignView {
    /// `monomials:D` or comma-separated basis functions.
    pub basis: String,
    /// Effort objective.
    pub objective: Objective,
    /// Certified rate is c̄ − δ.
    pub delta: f64,
    /// Branch-and-bound depth budget.
    pub max_depth: u32,
    /// Branch-and-bound time budget (s).
    pub time_limit_secs: f64,
    /// Centre of the largest-box search, comma-separated.
    pub around: String,
}

impl Default for DesignView {
    fn default() -> Self {
        Self {
            basis: "monomials:2".into(),
            objective: Objective::MaxAbs,
            delta: 1e-6,
            max_depth: 40,
            time_limit_secs: 10.0,
            around: String::new(),
        }
    }
}

/// What the user asked the panel for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DesignAction {
    /// Run the LP synthesis and put the law into u⁺.
    Synthesize,
    /// Certify the current system.
    Certify,
    /// Stop a running certification.
    Stop,
    /// Search diagonal weights (μ1/μ∞).
    Weights,
    /// Put the weights found into the norm.
    ApplyWeights,
    /// Search a metric P for the 2-norm (any n).
    Metric,
    /// Put the metric found into the norm.
    ApplyMetric,
    /// Grow the largest certified box around the typed point.
    GrowBox,
    /// Prove the rate under measurement errors of H.
    Margin,
}

/// One section of the panel.
/// P as the editor's metric field reads it: rows separated by `;`.
pub fn metric_text(p: &[Vec<f64>]) -> String {
    p.iter()
        .map(|r| {
            r.iter()
                .map(|v| format!("{v}"))
                .collect::<Vec<_>>()
                .join(", ")
        })
        .collect::<Vec<_>>()
        .join("; ")
}

type SectionUi = fn(&mut DesignView, &mut egui::Ui, &DesignState) -> Option<DesignAction>;

impl DesignView {
    /// Draws the panel; returns what the user asked for.
    pub fn ui(&mut self, ui: &mut egui::Ui, model: &Model) -> Option<DesignAction> {
        let state = &model.design;
        ui.heading("Design assistant");
        let mut action = self.synthesis_ui(ui, state);
        let sections: [SectionUi; 5] = [
            Self::certificate_section_ui,
            Self::box_ui,
            Self::weights_ui,
            Self::metric_ui,
            Self::margin_ui,
        ];
        for section in sections {
            ui.separator();
            action = section(self, ui, state).or(action);
        }
        action
    }

    /// The basis, the effort objective, Synthesize and its outcome.
    fn synthesis_ui(&mut self, ui: &mut egui::Ui, state: &DesignState) -> Option<DesignAction> {
        let mut action = None;
        ui.label(
            "u⁺ = Σ θₖφₖ, by LP (norms 1, ∞), cones (2-norm, metrics; n = 2) or cutting-plane LMIs (2-norm, metrics; n ≥ 3: type H along g)",
        );
        ui.horizontal(|ui| {
            let l = ui.label("basis");
            ui.add(
                egui::TextEdit::singleline(&mut self.basis)
                    .desired_width(150.0)
                    .hint_text("monomials:2 or x2, x2^2"),
            )
            .labelled_by(l.id)
            .on_hover_text("monomials:D, or functions of the states separated by commas");
        });
        ui.horizontal(|ui| {
            egui::ComboBox::from_label("effort")
                .selected_text(match self.objective {
                    Objective::MaxAbs => "max |u⁺| on S⁺",
                    Objective::SumAbs => "Σ |θ|",
                })
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut self.objective, Objective::MaxAbs, "max |u⁺| on S⁺");
                    ui.selectable_value(&mut self.objective, Objective::SumAbs, "Σ |θ|");
                })
                .response
                .on_hover_text("what the synthesis keeps small: the peak |u⁺| on S⁺, or the sum of the coefficients' sizes");
        });
        ui.add_enabled_ui(state.synthesis_job.is_none(), |ui| {
            if ui
                .button("Synthesize")
                .on_hover_text("solve the LP, fill u+ and certify the result")
                .clicked()
            {
                action = Some(DesignAction::Synthesize);
            }
        });
        if state.synthesis_job.is_some() {
            ui.horizontal(|ui| {
                crate::ui::working(ui);
                ui.label("solving…");
            });
        }
        match &state.synthesis {
            Some(Ok(s)) => {
                for (j, u) in s.u_plus.iter().enumerate() {
                    ui.label(egui::RichText::new(format!("u+[{}] = {u}", j + 1)).monospace());
                }
                let effort = s
                    .peak
                    .as_ref()
                    .map_or_else(|| crate::ui::number_short(s.effort), |p| p.describe());
                ui.label(plain(&format!(
                    "effort {effort} ({}) · {} points ({} on Σ) · {} round(s)",
                    s.objective.as_str(),
                    s.constraint_points,
                    s.sigma_points,
                    s.rounds
                )));
                for w in &s.warnings {
                    ui.colored_label(ui.visuals().warn_fg_color, plain(w));
                }
            }
            Some(Err(e)) => {
                ui.colored_label(ui.visuals().error_fg_color, plain(e));
            }
            None => {}
        }
        action
    }

    /// δ and depth, Certify/Stop and the certificate.
    fn certificate_section_ui(
        &mut self,
        ui: &mut egui::Ui,
        state: &DesignState,
    ) -> Option<DesignAction> {
        let mut action = None;
        ui.strong("Certificate on C_d");
        ui.horizontal(|ui| {
            let l = ui.label("δ");
            ui.add(
                egui::DragValue::new(&mut self.delta)
                    .speed(1e-7)
                    .range(0.0..=1.0)
                    .custom_formatter(|v, _| format!("{v:.1e}")),
            )
            .labelled_by(l.id)
            .on_hover_text("the rate proved is c_bar − δ");
            let l = ui.label("depth");
            ui.add(egui::DragValue::new(&mut self.max_depth).range(1..=64))
                .labelled_by(l.id)
                .on_hover_text("how many times a box may be bisected before it is left undecided");
        });
        ui.horizontal(|ui| {
            if state.certifier.is_some() {
                if ui
                    .button("Stop")
                    .on_hover_text("stop the certificate")
                    .clicked()
                {
                    action = Some(DesignAction::Stop);
                }
                crate::ui::working(ui);
                match state.certifier.as_ref().and_then(Background::job) {
                    Some(c) => ui.label(format!("{} boxes…", c.evaluated())),
                    None => ui.label("on a worker…"),
                };
            } else if ui
                .button("Certify")
                .on_hover_text("interval branch-and-bound over C_d")
                .clicked()
            {
                action = Some(DesignAction::Certify);
            }
        });
        if let Some(c) = &state.certificate {
            certificate_ui(ui, c);
        }
        action
    }

    /// The largest certified box around a point, and its forward invariance.
    fn box_ui(&mut self, ui: &mut egui::Ui, state: &DesignState) -> Option<DesignAction> {
        let mut action = None;
        ui.strong("Largest certified box, invariance");
        ui.horizontal(|ui| {
            let l = ui.label("around");
            ui.add(
                egui::TextEdit::singleline(&mut self.around)
                    .desired_width(110.0)
                    .hint_text("x1, x2, ..."),
            )
            .labelled_by(l.id)
            .on_hover_text(
                "the point the box grows around, one number per state (empty: the centre of C_d)",
            );
            if state.grower.is_some() {
                crate::ui::working(ui);
            } else if ui
                .button("Grow box")
                .on_hover_text("largest box around the point where the conditions are certified")
                .clicked()
            {
                action = Some(DesignAction::GrowBox);
            }
        });
        match &state.largest {
            Some(Ok(b)) if b.region.is_empty() => {
                ui.colored_label(
                    ui.visuals().warn_fg_color,
                    "no box around the point certifies",
                );
            }
            Some(Ok(b)) => {
                let sides: Vec<String> = b
                    .region
                    .iter()
                    // Exact: a rounded side could claim more than was certified.
                    .map(|r| format!("[{}, {}]", crate::ui::number(r[0]), crate::ui::number(r[1])))
                    .collect();
                ui.label(format!("certified on {}", sides.join(" x ")));
                match b
                    .invariance
                    .as_ref()
                    .map(|i| (i.verdict, i.outward.as_ref()))
                {
                    Some((Verdict::Certified, _)) => {
                        ui.label("forward invariant: the field points inward on every face");
                    }
                    Some((_, Some(o))) => {
                        ui.colored_label(
                            ui.visuals().warn_fg_color,
                            format!(
                                "not forward invariant: points out on the {} face of {} at {}",
                                o.side,
                                o.state,
                                crate::ui::point(&o.x)
                            ),
                        );
                    }
                    _ => {
                        let why = b.invariance.as_ref().map_or(String::new(), |i| {
                            i.notes
                                .iter()
                                .skip(1)
                                .cloned()
                                .collect::<Vec<_>>()
                                .join("; ")
                        });
                        ui.label("forward invariance undecided")
                            .on_hover_text(if why.is_empty() {
                                "within the budget".into()
                            } else {
                                plain(&why)
                            });
                    }
                }
            }
            Some(Err(e)) => {
                ui.colored_label(ui.visuals().error_fg_color, plain(e));
            }
            None => {}
        }
        action
    }

    /// The diagonal weight search and Apply.
    fn weights_ui(&mut self, ui: &mut egui::Ui, state: &DesignState) -> Option<DesignAction> {
        let mut action = None;
        ui.strong("Norm weights (1 and inf norms)");
        ui.horizontal(|ui| {
            if ui
                .button("Search weights")
                .on_hover_text("diagonal W that enlarges the open loop's contraction region in C_d")
                .clicked()
            {
                action = Some(DesignAction::Weights);
            }
            if matches!(state.weights, Some(Ok(_)))
                && ui
                    .button("Apply")
                    .on_hover_text("use these weights as the norm's W")
                    .clicked()
            {
                action = Some(DesignAction::ApplyWeights);
            }
        });
        match &state.weights {
            Some(Ok(w)) => {
                ui.label(format!(
                    "W = diag({}): contracting {:.1}% -> {:.1}% of C_d, area gained {} (on samples)",
                    w.weights
                        .iter()
                        .map(|v| crate::ui::number(*v))
                        .collect::<Vec<_>>()
                        .join(", "),
                    100.0 * w.fraction_before,
                    100.0 * w.fraction_after,
                    crate::ui::number_short(w.area_gained)
                ));
            }
            Some(Err(e)) => {
                ui.colored_label(ui.visuals().error_fg_color, plain(e));
            }
            None => {}
        }
        action
    }

    /// The metric search for the 2-norm and Apply.
    fn metric_ui(&mut self, ui: &mut egui::Ui, state: &DesignState) -> Option<DesignAction> {
        let mut action = None;
        ui.strong("Metric P (2-norm)");
        ui.horizontal(|ui| {
            if state.metric_job.is_some() {
                crate::ui::working(ui);
                ui.label("searching…");
            } else if ui
                .button("Search metric")
                .on_hover_text("P with I ⪯ P ⪯ κI maximising the rate of the current u± on samples of C_d (bisection over LMIs; cutting planes for n ≥ 3)")
                .clicked()
            {
                action = Some(DesignAction::Metric);
            }
            if matches!(state.metric, Some(Ok(_)))
                && ui
                    .button("Apply")
                    .on_hover_text("use this P as the norm's metric")
                    .clicked()
            {
                action = Some(DesignAction::ApplyMetric);
            }
        });
        match &state.metric {
            Some(Ok(m)) => {
                ui.label(format!(
                    "P = [{}]: rate {} on the samples (κ = {}); the sampled check with it {} (not proved: Apply, then Certify)",
                    metric_text(&m.p),
                    crate::ui::number_short(m.rate),
                    crate::ui::number_short(m.condition),
                    if m.check.holds { "holds" } else { "fails" }
                ));
            }
            Some(Err(e)) => {
                ui.colored_label(ui.visuals().error_fg_color, plain(e));
            }
            None => {}
        }
        action
    }

    /// The measurement-error margin of the switching decision.
    fn margin_ui(&mut self, ui: &mut egui::Ui, state: &DesignState) -> Option<DesignAction> {
        let mut action = None;
        ui.strong("Measurement error of H");
        if ui
            .button("Margin")
            .on_hover_text("the rate proved when the switch sees H with an error |e| ≤ η (interval branch-and-bound on C_d)")
            .clicked()
        {
            action = Some(DesignAction::Margin);
        }
        match &state.margin {
            Some(Ok(m)) => {
                for (eta, rate) in &m.table {
                    ui.label(format!(
                        "η = {}: rate ≥ {}",
                        crate::ui::number_short(*eta),
                        crate::ui::number_short(*rate)
                    ));
                }
                ui.label(format!(
                    "largest η keeping rate {}: {}",
                    crate::ui::number_short(m.required_rate),
                    crate::ui::number_short(m.eta_max)
                ));
                ui.weak(format!("proved with {} boxes per η", m.max_boxes));
            }
            Some(Err(e)) => {
                ui.colored_label(ui.visuals().error_fg_color, plain(e));
            }
            None => {}
        }
        action
    }
}

fn certificate_ui(ui: &mut egui::Ui, c: &Certificate) {
    {
        {
            let ok = egui::Color32::from_rgb(0, 140, 60);
            let (text, colour) = match c.verdict {
                Verdict::Certified => ("CERTIFIED", ok),
                Verdict::Counterexample => ("COUNTEREXAMPLE", ui.visuals().error_fg_color),
                Verdict::Undecided => ("UNDECIDED", ui.visuals().warn_fg_color),
            };
            ui.colored_label(
                colour,
                egui::RichText::new(format!("{text} at rate {}", crate::ui::number(c.rate)))
                    .strong(),
            );
            ui.label(format!(
                "{} certified, {} undecided, {} counterexample boxes · {} of C_d certified · {:.2} s",
                c.certified,
                c.undecided,
                c.counterexample_boxes,
                crate::ui::text::certified_percent(c),
                c.elapsed_secs
            ));
            if let Some(x) = &c.counterexample {
                ui.label(format!(
                    // Exact numbers: the bound is a proof, a rounded one might not be.
                    "condition {} fails at ({}): mu >= {} > {}",
                    x.condition,
                    x.x.iter()
                        .map(|v| crate::ui::number(*v))
                        .collect::<Vec<_>>()
                        .join(", "),
                    crate::ui::number(x.mu_lower),
                    crate::ui::number(x.limit)
                ));
            }
            for n in &c.notes {
                ui.small(plain(n));
            }
        }
    }
}
