//! The system editor (side panel): states, f, g, u±, H, parameters, norm, c̄, C_d and the
//! solver. Errors show inline under the field with the offending span highlighted (an
//! undefined name with the offer to make it a parameter, `new_parameter`), while the views keep the
//! last good system; the formulas are shown typeset (`formulas`).

mod formulas;
mod new_parameter;
mod solver;
mod uncertainty;

use std::collections::BTreeMap;

use crate::core::analysis::Slice;
use crate::core::model::measure::NormKind;
use crate::core::model::scenario::{
    MeasureSpec, PairSpec, Scenario, ScenarioError, SimulationSpec, ViewSpec,
};
use crate::core::model::system::System;
use crate::ui::Model;
use uncertainty::{slider_range, uncertainty_band};

/// An error attached to one field of the editor (`f[2]`, `g[1][1]`, `switching`, …).
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    /// Field name; empty for errors about the whole scenario.
    pub field: String,
    /// What is wrong.
    pub message: String,
    /// Byte span in the field's text.
    pub span: Option<std::ops::Range<usize>>,
}

/// What an edit changed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Change {
    /// Nothing.
    None,
    /// Only c̄ (re-threshold, no recompile).
    CBar(f64),
    /// Anything else (recompile).
    System,
    /// An edit to adopt at once (a parameter added for an undefined name).
    Now,
}

/// Weighting of the norm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
pub enum Weighting {
    /// Plain p-norm.
    None,
    /// Diagonal W.
    Diagonal,
    /// Metric P (2-norm).
    Metric,
}

/// One parameter with its slider range.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
pub struct Param {
    /// Name.
    pub name: String,
    /// Value.
    pub value: f64,
    /// Slider range.
    pub range: [f64; 2],
    /// The plant's uncertainty range from the scenario, kept through edits.
    #[serde(default)]
    pub uncertainty: Option<[f64; 2]>,
}

/// Editor state (persisted).
#[derive(Debug, Clone, serde::Deserialize, serde::Serialize)]
#[serde(default)]
pub struct SystemEditor {
    /// Scenario name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Whether the description is shown as an editable field.
    #[serde(skip)]
    pub editing_description: bool,
    /// State names, comma-separated.
    pub states: String,
    /// Input names, comma-separated.
    pub inputs: String,
    /// f entries.
    pub f: Vec<String>,
    /// g entries, n×m.
    pub g: Vec<Vec<String>>,
    /// u+ entries.
    pub u_plus: Vec<String>,
    /// u- entries.
    pub u_minus: Vec<String>,
    /// û entries for the effort comparison (empty = u+ everywhere).
    pub u_continuous: Vec<String>,
    /// Use H = μ(∂f/∂x) + c_bar.
    pub auto_switching: bool,
    /// Typed H.
    pub switching: String,
    /// Parameters.
    pub params: Vec<Param>,
    /// Norm.
    pub norm: NormKind,
    /// Weighting.
    pub weighting: Weighting,
    /// Diagonal weights, comma-separated.
    pub weights: String,
    /// Metric P, rows separated by `;`.
    pub metric: String,
    /// c_bar.
    pub c_bar: f64,
    /// C_d box per state (None: unbounded, shown with the default window).
    pub region: Vec<Option<[f64; 2]>>,
    /// Plotted axes.
    pub axes: [usize; 2],
    /// Values of the states that are not plotted.
    pub fixed: Vec<f64>,
    /// Integrator settings.
    pub simulation: SimulationSpec,
    /// The final time of every pair (s); written to each pair's `t_end`.
    pub t_end: f64,
    /// Show the formulas typeset.
    pub show_formulas: bool,
    /// Set when an edit asks to be adopted at once.
    #[serde(skip)]
    pub adopt_now: bool,
    /// Pairs (from the file).
    pub pairs: Vec<PairSpec>,
    /// The disturbance of the robustness margins (from the file).
    pub disturbance: Option<crate::core::model::scenario::DisturbanceSpec>,
    /// The current error, if the last edit did not compile.
    #[serde(skip)]
    pub error: Option<FieldError>,
    /// Show the Jacobians.
    pub show_jacobians: bool,
}

impl Default for SystemEditor {
    fn default() -> Self {
        Self::from_scenario(&crate::core::model::shipped::shipped("example1"))
    }
}

fn split_names(s: &str) -> Vec<String> {
    s.split(',')
        .map(|p| p.trim().to_string())
        .filter(|p| !p.is_empty())
        .collect()
}

fn parse_numbers(s: &str, what: &str) -> Result<Vec<f64>, ScenarioError> {
    s.split(',')
        .map(|p| p.trim())
        .filter(|p| !p.is_empty())
        .map(|p| {
            p.parse::<f64>()
                .map_err(|_| ScenarioError::Invalid(format!("{what}: `{p}` is not a number")))
        })
        .collect()
}

impl SystemEditor {
    /// Fills the editor from a scenario.
    pub fn from_scenario(sc: &Scenario) -> Self {
        let n = sc.n();
        let m = sc.m();
        let (ax, ay) = sc.view_axes();
        let (weighting, weights, metric) = match (&sc.measure.weights, &sc.measure.metric) {
            (Some(w), _) => (Weighting::Diagonal, join(w), String::new()),
            (None, Some(p)) => (
                Weighting::Metric,
                String::new(),
                p.iter().map(|r| join(r)).collect::<Vec<_>>().join("; "),
            ),
            _ => (Weighting::None, vec!["1"; n].join(", "), String::new()),
        };
        Self {
            name: sc.name.clone(),
            description: sc.description.clone(),
            editing_description: false,
            states: sc.states.join(", "),
            inputs: sc.inputs.join(", "),
            f: sc.f.clone(),
            g: sc.g.clone().unwrap_or_else(|| vec![vec!["0".into(); m]; n]),
            u_plus: sc.u_plus.clone().unwrap_or_else(|| vec!["0".into(); m]),
            u_minus: sc.u_minus.clone().unwrap_or_else(|| vec!["0".into(); m]),
            u_continuous: sc.u_continuous.clone().unwrap_or_default(),
            auto_switching: sc.switching.trim() == "auto",
            switching: if sc.switching.trim() == "auto" {
                String::new()
            } else {
                sc.switching.clone()
            },
            params: sc
                .params
                .iter()
                .map(|(k, p)| (k, p.value, p.range))
                .map(|(k, v, uncertainty)| Param {
                    name: k.clone(),
                    value: v,
                    uncertainty,
                    range: slider_range(v, uncertainty),
                })
                .collect(),
            norm: sc.measure.norm,
            weighting,
            weights,
            metric,
            c_bar: sc.measure.c_bar,
            region: (0..n)
                .map(|i| sc.region.get(&sc.states[i]).copied())
                .collect(),
            axes: [ax, ay],
            fixed: (0..n).map(|i| sc.fixed_value(i)).collect(),
            simulation: sc.simulation.clone(),
            t_end: sc.pairs.first().map_or(5.0, |p| p.t_end),
            show_formulas: true,
            adopt_now: false,
            pairs: sc.pairs.clone(),
            disturbance: sc.disturbance.clone(),
            error: None,
            show_jacobians: true,
        }
    }

    /// Builds the scenario the editor describes (validated).
    pub fn to_scenario(&self) -> Result<Scenario, ScenarioError> {
        let states = split_names(&self.states);
        let inputs = split_names(&self.inputs);
        let n = states.len();
        let (measure_weights, measure_metric) = match self.weighting {
            Weighting::None => (None, None),
            Weighting::Diagonal => (Some(parse_numbers(&self.weights, "weights")?), None),
            Weighting::Metric => {
                let rows: Result<Vec<Vec<f64>>, _> = self
                    .metric
                    .split(';')
                    .map(|r| parse_numbers(r, "metric P"))
                    .collect();
                (None, Some(rows?))
            }
        };
        let mut region = BTreeMap::new();
        for (i, s) in states.iter().enumerate() {
            if let Some(Some(r)) = self.region.get(i) {
                region.insert(s.clone(), *r);
            }
        }
        let axes = if n >= 2 && self.axes[0] < n && self.axes[1] < n && self.axes[0] != self.axes[1]
        {
            Some([states[self.axes[0]].clone(), states[self.axes[1]].clone()])
        } else {
            None
        };
        let mut fixed = BTreeMap::new();
        for (i, s) in states.iter().enumerate() {
            if n > 2 && i != self.axes[0] && i != self.axes[1] {
                fixed.insert(s.clone(), self.fixed.get(i).copied().unwrap_or(0.0));
            }
        }
        if !(self.t_end.is_finite() && self.t_end > 0.0) {
            return Err(ScenarioError::Invalid(
                "t_end must be positive and finite".into(),
            ));
        }
        let sc = Scenario {
            name: self.name.clone(),
            description: self.description.clone(),
            states,
            inputs,
            f: self.f.clone(),
            g: Some(self.g.clone()),
            u_plus: Some(self.u_plus.clone()),
            u_minus: Some(self.u_minus.clone()),
            u_continuous: if self.u_continuous.iter().all(|s| s.trim().is_empty()) {
                None
            } else {
                Some(self.u_continuous.clone())
            },
            switching: if self.auto_switching {
                "auto".into()
            } else {
                self.switching.clone()
            },
            params: self
                .params
                .iter()
                .map(|p| {
                    let param = crate::core::model::param::Param {
                        value: p.value,
                        range: p.uncertainty,
                    };
                    (p.name.clone(), param)
                })
                .collect(),
            measure: MeasureSpec {
                norm: self.norm,
                weights: measure_weights,
                metric: measure_metric,
                c_bar: self.c_bar,
            },
            region,
            view: ViewSpec { axes, fixed },
            simulation: self.simulation.clone(),
            pairs: self
                .pairs
                .iter()
                .filter(|p| p.x0.len() == n && p.y0.len() == n)
                .map(|p| PairSpec {
                    t_end: self.t_end,
                    ..p.clone()
                })
                .collect(),
            // Kept while its input still exists.
            disturbance: self
                .disturbance
                .clone()
                .filter(|d| self.inputs.split(',').any(|i| i.trim() == d.input)),
        };
        sc.validate_shape()?;
        Ok(sc)
    }

    /// Keeps a requested slice valid for a (possibly new) system: the fixed values follow
    /// the editor; a change of plotted axes starts from the new axes' ranges (the old window
    /// was in other coordinates).
    pub fn adjust_slice(&self, mut s: Slice, sys: &System) -> Slice {
        let fresh = Slice::from_system(sys);
        if (s.ax, s.ay) != (fresh.ax, fresh.ay) {
            return fresh;
        }
        s.base = fresh.base;
        s
    }

    fn resize(&mut self) {
        let n = split_names(&self.states).len().max(1);
        let m = split_names(&self.inputs).len().max(1);
        self.f.resize(n, "0".into());
        self.g.resize(n, vec!["0".into(); m]);
        for row in &mut self.g {
            row.resize(m, "0".into());
        }
        self.u_plus.resize(m, "0".into());
        self.u_minus.resize(m, "0".into());
        if !self.u_continuous.is_empty() {
            self.u_continuous.resize(m, String::new());
        }
        self.region.resize(n, Some([-5.0, 5.0]));
        self.fixed.resize(n, 0.0);
        for a in &mut self.axes {
            if *a >= n {
                *a = 0;
            }
        }
        if n >= 2 && self.axes[0] == self.axes[1] {
            self.axes = [0, 1];
        }
    }

    /// The current error when it is about C_d (`[region]`, a box that is empty or not
    /// finite): shown beside the C_d fields rather than at the top.
    fn region_error(&self) -> Option<&FieldError> {
        self.error
            .as_ref()
            .filter(|e| e.field.is_empty() && e.message.starts_with("[region]"))
    }

    fn field_error_ui(&self, ui: &mut egui::Ui, field: &str, text: &str) {
        let Some(e) = &self.error else { return };
        if e.field != field {
            return;
        }
        error_with_span_ui(ui, text, e);
    }

    fn expr_ui(&mut self, ui: &mut egui::Ui, label: &str, field: &str, text: &mut String) -> bool {
        let has_error = self.error.as_ref().is_some_and(|e| e.field == field);
        let changed = ui
            .horizontal(|ui| {
                let l = ui.label(label);
                let mut edit = egui::TextEdit::singleline(text)
                    .desired_width(f32::INFINITY)
                    .font(egui::TextStyle::Monospace);
                if has_error {
                    edit = edit.background_color(ui.visuals().error_fg_color.gamma_multiply(0.15));
                }
                ui.add(edit)
                    .labelled_by(l.id)
                    .on_hover_text(format!(
                        "{label}: an expression in the states and parameters (+ − * / ^, sin, exp, …); adopted when you pause typing or press Enter"
                    ))
                    .changed()
            })
            .inner;
        self.field_error_ui(ui, field, text);
        self.offer_ui(ui, field, text);
        changed
    }

    /// Draws the editor; returns what changed.
    pub fn ui(&mut self, ui: &mut egui::Ui, model: &Model) -> Change {
        let system = model.system.as_deref();
        ui.heading("System");
        let mut sys_changed = self.identity_ui(ui);
        if sys_changed {
            self.resize();
        }
        let states = split_names(&self.states);
        let inputs = split_names(&self.inputs);
        ui.separator();
        sys_changed |= self.dynamics_ui(ui, &states);
        ui.separator();
        sys_changed |= self.laws_ui(ui, &inputs);
        sys_changed |= self.params_ui(ui);
        ui.separator();
        let (norm_changed, c_bar) = self.norm_ui(ui);
        sys_changed |= norm_changed;
        ui.separator();
        sys_changed |= self.region_ui(ui, &states);
        // Below the fields the browser test clicks by position.
        ui.separator();
        self.formulas_ui(ui);
        ui.separator();
        sys_changed |= self.solver_ui(ui);
        if let Some(sys) = system {
            self.jacobians_ui(ui, sys);
        }
        match c_bar {
            _ if std::mem::take(&mut self.adopt_now) => Change::Now,
            _ if sys_changed => Change::System,
            Some(c) => Change::CBar(c),
            None => Change::None,
        }
    }

    /// The scenario's name and description (Save and Export follow them), its states and inputs.
    fn identity_ui(&mut self, ui: &mut egui::Ui) -> bool {
        let mut sys_changed = false;
        // The name and description are the scenario's own: Save and Export follow them.
        ui.horizontal(|ui| {
            let l = ui.label("name");
            sys_changed |= ui
                .text_edit_singleline(&mut self.name)
                .labelled_by(l.id)
                .on_hover_text(
                    "the scenario's name: the title, and the file name of Save and Export",
                )
                .changed();
        });
        ui.horizontal(|ui| {
            ui.label("description");
            ui.toggle_value(&mut self.editing_description, "edit")
                .on_hover_text("edit the description (what the scenario teaches)");
        });
        if self.editing_description {
            sys_changed |= ui
                .add(
                    egui::TextEdit::multiline(&mut self.description)
                        .desired_rows(2)
                        .desired_width(f32::INFINITY),
                )
                .on_hover_text("what the scenario teaches; saved with it")
                .changed();
        } else if !self.description.is_empty() {
            ui.label(crate::ui::plain(&self.description));
        }
        if let Some(e) = &self.error
            && e.field.is_empty()
            && self.region_error().is_none()
        {
            ui.colored_label(ui.visuals().error_fg_color, crate::ui::plain(&e.message));
        }
        ui.horizontal(|ui| {
            let l = ui.label("states");
            sys_changed |= ui
                .text_edit_singleline(&mut self.states)
                .labelled_by(l.id)
                .on_hover_text("the state names, separated by commas (x1, x2): one f per state")
                .changed();
        });
        ui.horizontal(|ui| {
            let l = ui.label("inputs");
            sys_changed |= ui
                .text_edit_singleline(&mut self.inputs)
                .labelled_by(l.id)
                .on_hover_text(
                    "the input names, separated by commas: one column of g and one u⁺, u⁻ each",
                )
                .changed();
        });
        sys_changed
    }

    /// f and g, one field per entry.
    fn dynamics_ui(&mut self, ui: &mut egui::Ui, states: &[String]) -> bool {
        let mut sys_changed = false;
        ui.label("dx/dt = f(x) + g(x)·u");
        for i in 0..self.f.len() {
            let name = states
                .get(i)
                .cloned()
                .unwrap_or_else(|| format!("x{}", i + 1));
            let mut t = std::mem::take(&mut self.f[i]);
            sys_changed |=
                self.expr_ui(ui, &format!("f[{name}]"), &format!("f[{}]", i + 1), &mut t);
            self.f[i] = t;
        }
        for i in 0..self.g.len() {
            for j in 0..self.g[i].len() {
                let mut t = std::mem::take(&mut self.g[i][j]);
                sys_changed |= self.expr_ui(
                    ui,
                    &format!("g[{}][{}]", i + 1, j + 1),
                    &format!("g[{}][{}]", i + 1, j + 1),
                    &mut t,
                );
                self.g[i][j] = t;
            }
        }
        sys_changed
    }

    /// u⁺ and u⁻ per input, and H (automatic or typed).
    fn laws_ui(&mut self, ui: &mut egui::Ui, inputs: &[String]) -> bool {
        let mut sys_changed = false;
        for k in 0..self.u_plus.len() {
            let name = inputs.get(k).cloned().unwrap_or_else(|| "u".into());
            let mut t = std::mem::take(&mut self.u_plus[k]);
            sys_changed |= self.expr_ui(
                ui,
                &format!("{name}⁺"),
                &format!("u_plus[{}]", k + 1),
                &mut t,
            );
            self.u_plus[k] = t;
            let mut t = std::mem::take(&mut self.u_minus[k]);
            sys_changed |= self.expr_ui(
                ui,
                &format!("{name}⁻"),
                &format!("u_minus[{}]", k + 1),
                &mut t,
            );
            self.u_minus[k] = t;
        }
        ui.horizontal(|ui| {
            sys_changed |= ui
                .checkbox(&mut self.auto_switching, "H = μ(∂f/∂x) + c_bar (auto)")
                .on_hover_text(
                    "the switching function H: automatic, where the open loop contracts at rate c_bar (H < 0); off: type H",
                )
                .changed();
        });
        if !self.auto_switching {
            let mut t = std::mem::take(&mut self.switching);
            sys_changed |= self.expr_ui(ui, "H", "switching", &mut t);
            self.switching = t;
        }
        sys_changed
    }

    /// A slider per parameter (dragging past the range is allowed).
    fn params_ui(&mut self, ui: &mut egui::Ui) -> bool {
        let mut sys_changed = false;
        if !self.params.is_empty() {
            ui.separator();
            ui.label("Parameters");
            for p in &mut self.params {
                ui.horizontal(|ui| {
                    let name = ui.label(&p.name);
                    let slider = ui
                        .add(
                            crate::ui::text::short_slider(egui::Slider::new(
                                &mut p.value,
                                p.range[0]..=p.range[1],
                            ))
                            .clamping(egui::SliderClamping::Never),
                        )
                        .labelled_by(name.id)
                        .on_hover_text(format!(
                            "the parameter {}: drag, or click to type (past the slider's range too); the slider moves the nominal value, the one the controller uses",
                            p.name
                        ));
                    sys_changed |= slider.changed();
                    if let Some(r) = p.uncertainty {
                        uncertainty_band(ui, slider.rect, p.range, r);
                        let d = crate::ui::text::display;
                        ui.label(format!("{} ∈ [{}, {}]", p.name, d(r[0]), d(r[1])))
                            .on_hover_text(format!(
                                "the plant's uncertainty (shaded on the slider's track): f and g hold for every {} in [{}, {}], the controller uses the slider's nominal value; set in the scenario's [params]",
                                p.name, d(r[0]), d(r[1])
                            ));
                    }
                });
            }
        }
        sys_changed
    }

    /// The norm, its weights or metric, and c̄ (a c̄ change needs no recompilation: it is
    /// returned apart).
    fn norm_ui(&mut self, ui: &mut egui::Ui) -> (bool, Option<f64>) {
        let mut sys_changed = false;
        ui.label("Norm and rate");
        ui.horizontal(|ui| {
            let before = (self.norm, self.weighting);
            egui::ComboBox::from_label("norm")
                .selected_text(match self.norm {
                    NormKind::One => "μ1",
                    NormKind::Two => "μ2",
                    NormKind::Inf => "μ∞",
                })
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut self.norm, NormKind::One, "μ1");
                    ui.selectable_value(&mut self.norm, NormKind::Two, "μ2");
                    ui.selectable_value(&mut self.norm, NormKind::Inf, "μ∞");
                })
                .response
                .on_hover_text("the matrix measure μ of the contraction conditions: of the 1-, 2- or ∞-norm");
            egui::ComboBox::from_label("weights")
                .selected_text(match self.weighting {
                    Weighting::None => "none",
                    Weighting::Diagonal => "diagonal W",
                    Weighting::Metric => "metric P",
                })
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut self.weighting, Weighting::None, "none");
                    ui.selectable_value(&mut self.weighting, Weighting::Diagonal, "diagonal W");
                    ui.selectable_value(&mut self.weighting, Weighting::Metric, "metric P");
                })
                .response
                .on_hover_text("weights of the norm: none, |Wx| with a diagonal W, or sqrt(xᵀPx) with a metric P (2-norm)");
            if self.weighting == Weighting::Metric && self.norm != NormKind::Two {
                self.norm = NormKind::Two;
            }
            sys_changed |= before != (self.norm, self.weighting);
        });
        match self.weighting {
            Weighting::Diagonal => {
                ui.horizontal(|ui| {
                    let name = ui.label("W = diag(");
                    sys_changed |= ui
                        .text_edit_singleline(&mut self.weights)
                        .labelled_by(name.id)
                        .on_hover_text(
                            "the diagonal of W, one positive number per state, separated by commas",
                        )
                        .changed();
                    ui.label(")");
                });
            }
            Weighting::Metric => {
                ui.horizontal(|ui| {
                    let name = ui.label("P rows (a, b; c, d)");
                    sys_changed |= ui
                        .text_edit_singleline(&mut self.metric)
                        .labelled_by(name.id)
                        .on_hover_text("the symmetric positive definite P, rows separated by ; and entries by ,")
                        .changed();
                });
            }
            Weighting::None => {}
        }
        let mut c = self.c_bar;
        let resp = ui
            .add(
                crate::ui::text::short_slider(egui::Slider::new(&mut c, 0.0..=10.0))
                    .text("c_bar (desired rate)")
                    .clamping(egui::SliderClamping::Never),
            )
            .on_hover_text("the contraction rate asked for: the conditions need μ ≤ −c_bar");
        let c_bar = resp.changed().then_some(c);
        (sys_changed, c_bar)
    }

    /// C_d per state, and for n > 2 the plotted axes and the fixed values of the others.
    fn region_ui(&mut self, ui: &mut egui::Ui, states: &[String]) -> bool {
        let mut sys_changed = false;
        ui.label("C_d box and view");
        for (i, name) in states.iter().enumerate() {
            ui.horizontal(|ui| {
                let mut bounded = self.region.get(i).copied().flatten().is_some();
                if ui
                    .checkbox(&mut bounded, name.as_str())
                    .on_hover_text(format!(
                        "bound {name} in C_d (the box the conditions are checked on); unbounded: plotted over [-5, 5]"
                    ))
                    .changed()
                {
                    self.region[i] = if bounded { Some([-5.0, 5.0]) } else { None };
                    sys_changed = true;
                }
                if let Some(Some(r)) = self.region.get_mut(i) {
                    sys_changed |= ui
                        .add(
                            crate::ui::text::short_drag(egui::DragValue::new(&mut r[0]))
                                .speed(0.1)
                                .prefix("from "),
                        )
                        .on_hover_text(format!("the lower end of C_d in {name}"))
                        .changed();
                    sys_changed |= ui
                        .add(
                            crate::ui::text::short_drag(egui::DragValue::new(&mut r[1]))
                                .speed(0.1)
                                .prefix("to "),
                        )
                        .on_hover_text(format!("the upper end of C_d in {name}"))
                        .changed();
                }
            });
        }
        if let Some(e) = self.region_error() {
            ui.colored_label(ui.visuals().error_fg_color, crate::ui::plain(&e.message));
        }
        if states.len() > 2 {
            ui.horizontal(|ui| {
                for (k, label) in ["horizontal", "vertical"].iter().enumerate() {
                    let before = self.axes[k];
                    egui::ComboBox::from_label(*label)
                        .selected_text(states.get(self.axes[k]).cloned().unwrap_or_default())
                        .show_ui(ui, |ui| {
                            for (i, s) in states.iter().enumerate() {
                                ui.selectable_value(&mut self.axes[k], i, s);
                            }
                        })
                        .response
                        .on_hover_text(format!("the state on the {label} axis of the plots"));
                    sys_changed |= before != self.axes[k];
                }
            });
            for (i, s) in states.iter().enumerate() {
                if i != self.axes[0] && i != self.axes[1] {
                    let r = self.region.get(i).copied().flatten().unwrap_or([-5.0, 5.0]);
                    sys_changed |= ui
                        .add(
                            crate::ui::text::short_slider(egui::Slider::new(
                                &mut self.fixed[i],
                                r[0]..=r[1],
                            ))
                            .text(format!("{s} (fixed)")),
                        )
                        .on_hover_text(format!("the value {s} is held at in the plotted plane"))
                        .changed();
                }
            }
        }
        sys_changed
    }
}

fn join(v: &[f64]) -> String {
    v.iter()
        .map(|x| crate::ui::number(*x))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Shows an error message with the offending span of `text` highlighted.
pub fn error_with_span_ui(ui: &mut egui::Ui, text: &str, e: &FieldError) {
    let err = ui.visuals().error_fg_color;
    ui.colored_label(err, crate::ui::plain(&e.message));
    if let Some(span) = &e.span {
        let start = span.start.min(text.len());
        let end = span.end.clamp(start, text.len());
        if text.is_char_boundary(start) && text.is_char_boundary(end) {
            let mut job = egui::text::LayoutJob::default();
            let mono = egui::FontId::monospace(12.0);
            let normal = egui::TextFormat {
                font_id: mono.clone(),
                color: ui.visuals().text_color(),
                ..Default::default()
            };
            let marked = egui::TextFormat {
                font_id: mono,
                color: egui::Color32::WHITE,
                background: err,
                underline: egui::Stroke::new(1.5, err),
                ..Default::default()
            };
            job.append(&text[..start], 0.0, normal.clone());
            job.append(
                if start == end { " " } else { &text[start..end] },
                0.0,
                marked,
            );
            job.append(&text[end..], 0.0, normal);
            ui.label(job);
        }
    }
}
