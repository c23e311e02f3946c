//! The Parameters view: the parameter plane of the system on screen. Two axes (two
//! parameters with ranges, or one and c̄) cut into N×N cells, each proved (green, shaded by
//! its proved rate), refuted (red; hovering names the witness state and parameter values)
//! or undecided (grey) over C_d × the cell, drawn as the cells are decided; the nominal
//! point marked; a click moves the nominal values there. A scenario without ranges gets a
//! short explanation of how to add one instead of a map.

use egui::{Color32, Pos2, Rect, Sense, Stroke, StrokeKind, vec2};

use crate::core::model::system::System;
use crate::core::verify::certify::Verdict;
use crate::core::verify::sweep::{C_BAR, SweepSpec};
use crate::ui::{Model, SweepMap, number_short};

/// Ticks per axis past the first, the ranges' ends included: five labels on x, four on y
/// (its name takes the middle one's place).
const AXIS_TICKS: usize = 4;

/// Cells per axis by default, and at most.
pub const DEFAULT_CELLS: usize = 16;
/// The most cells per axis the view offers.
pub const MAX_CELLS: usize = 64;

/// What the view shows where the scenario has no uncertain parameter.
pub const NO_RANGES: &str = "This scenario has no uncertain parameter, so there is no parameter plane to map. \
Give a parameter a range in the scenario's [params] (open the edited file, or write it): \
b = { value = 5.0, range = [4.5, 6.0] } — f and g then hold for every b in [4.5, 6], the \
controller (u±, H) uses the value 5, and this view maps where the conditions are proved \
over the range (one ranged parameter against the rate c̄, or any two).";

/// Parameters-view settings.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(default)]
pub struct ParamsView {
    /// The x axis: a parameter's name (empty or unknown: the first ranged one).
    pub x: String,
    /// The y axis: a parameter's name or `c_bar` (empty or unknown: the second ranged
    /// parameter, or c̄).
    pub y: String,
    /// Cells per axis (1 to [`MAX_CELLS`]).
    pub cells: usize,
}

impl Default for ParamsView {
    fn default() -> Self {
        Self {
            x: String::new(),
            y: String::new(),
            cells: DEFAULT_CELLS,
        }
    }
}

/// What a click on the map asks for: these nominal values (the x parameter's, and the y
/// parameter's or c̄), adopted as an edit.
#[derive(Debug, Clone, PartialEq)]
pub struct MoveNominal {
    /// The x parameter and its new value.
    pub x: (String, f64),
    /// The y parameter (or `c_bar`) and its new value.
    pub y: (String, f64),
}

impl ParamsView {
    /// The axes this view's choice comes to for `sys` (None: no uncertain parameter).
    pub fn axes(&self, sys: &System) -> Option<(String, String)> {
        let names: Vec<&str> = sys
            .uncertain_params()
            .iter()
            .map(|(k, _, _)| k.as_str())
            .collect();
        let first = *names.first()?;
        let x = if names.contains(&self.x.as_str()) {
            self.x.clone()
        } else {
            first.to_string()
        };
        let y = if (self.y == C_BAR || names.contains(&self.y.as_str())) && self.y != x {
            self.y.clone()
        } else {
            names
                .iter()
                .find(|n| **n != x)
                .map_or(C_BAR.to_string(), |n| n.to_string())
        };
        Some((x, y))
    }

    /// The plane this view asks for `sys` (None: no uncertain parameter).
    pub fn spec(&self, sys: &System) -> Option<SweepSpec> {
        let (x, y) = self.axes(sys)?;
        Some(SweepSpec::new(&x, &y, self.cells.clamp(1, MAX_CELLS)))
    }

    /// Draws the view with its controls; a click on the map asks to move the nominal point.
    pub fn ui(&mut self, ui: &mut egui::Ui, model: &Model) -> Option<MoveNominal> {
        let sys = model.system.clone()?;
        if sys.n_params() == 0 {
            ui.label(NO_RANGES);
            return None;
        }
        self.controls(ui, &sys);
        self.show(ui, model, false)
    }

    /// Draws the map as a figure (no controls, no hover).
    pub fn figure(&self, ui: &mut egui::Ui, model: &Model) {
        let Some(sys) = model.system.clone() else {
            return;
        };
        if sys.n_params() == 0 {
            ui.label(NO_RANGES);
            return;
        }
        let _ = self.show(ui, model, true);
    }

    fn controls(&mut self, ui: &mut egui::Ui, sys: &System) {
        let Some((x, y)) = self.axes(sys) else {
            return;
        };
        let names: Vec<String> = sys
            .uncertain_params()
            .iter()
            .map(|(k, _, _)| k.clone())
            .collect();
        ui.horizontal_wrapped(|ui| {
            let mut chosen_x = x.clone();
            egui::ComboBox::from_label("x axis")
                .selected_text(&chosen_x)
                .show_ui(ui, |ui| {
                    for n in &names {
                        ui.selectable_value(&mut chosen_x, n.clone(), n);
                    }
                })
                .response
                .on_hover_text("the parameter along x (any parameter with a range)");
            if chosen_x != x {
                self.x = chosen_x;
            }
            let mut chosen_y = y.clone();
            egui::ComboBox::from_label("y axis")
                .selected_text(axis_label(&chosen_y))
                .show_ui(ui, |ui| {
                    for n in names.iter().filter(|n| **n != x) {
                        ui.selectable_value(&mut chosen_y, n.clone(), n);
                    }
                    ui.selectable_value(&mut chosen_y, C_BAR.to_string(), "c̄");
                })
                .response
                .on_hover_text(
                    "the parameter along y, or the required rate c̄ (the controller keeps the scenario's c̄)",
                );
            if chosen_y != y {
                self.y = chosen_y;
            }
            ui.add(
                egui::DragValue::new(&mut self.cells)
                    .range(1..=MAX_CELLS)
                    .prefix("cells per axis: "),
            )
            .on_hover_text(format!(
                "cells per axis (1 to {MAX_CELLS}; the map is decided again on a change)"
            ));
        });
    }

    fn show(&self, ui: &mut egui::Ui, model: &Model, figure: bool) -> Option<MoveNominal> {
        let Some(map) = &model.sweep else {
            ui.label("the parameter plane starts once the heatmap's analysis is in…");
            return None;
        };
        if !figure {
            crate::ui::stale_marker(ui, model, &map.system);
        }
        let plane = match &map.plane {
            Ok(p) => p,
            Err(e) => {
                ui.colored_label(
                    ui.visuals().error_fg_color,
                    format!("no parameter plane: {e}"),
                );
                return None;
            }
        };
        let n = plane.cells;
        let status = format!(
            "{} of {} cells decided: {} certified, {} refuted, {} undecided{}",
            map.decided(),
            n * n,
            map.count(Verdict::Certified),
            map.count(Verdict::Counterexample),
            map.count(Verdict::Undecided),
            if map.done() { "" } else { " …" }
        );
        ui.horizontal(|ui| {
            if !map.done() && !figure {
                crate::ui::working(ui);
            }
            ui.label(status);
        });
        legend(ui);
        let size = ui.available_size() - vec2(0.0, if figure { 0.0 } else { 60.0 });
        let (outer, response) =
            ui.allocate_exact_size(size.max(vec2(120.0, 120.0)), Sense::click());
        response
            .widget_info(|| egui::WidgetInfo::labeled(egui::Role::Image, true, "parameter map"));
        let area = Rect::from_min_max(outer.min + vec2(56.0, 8.0), outer.max - vec2(12.0, 40.0));
        let painter = ui.painter_at(outer);
        let visuals = ui.visuals().clone();
        painter.rect_filled(area, 0.0, visuals.extreme_bg_color);
        let best = map
            .cells
            .iter()
            .flatten()
            .filter_map(|c| c.rate)
            .fold(0.0_f64, f64::max);
        let cell = vec2(area.width() / n as f32, area.height() / n as f32);
        let cell_rect = |i: usize, j: usize| {
            Rect::from_min_size(
                Pos2::new(
                    area.min.x + i as f32 * cell.x,
                    area.max.y - (j + 1) as f32 * cell.y,
                ),
                cell,
            )
        };
        for c in map.cells.iter().flatten() {
            painter.rect_filled(
                cell_rect(c.i, c.j).expand(0.5),
                0.0,
                colour(c.verdict, c.rate, best),
            );
        }
        painter.rect_stroke(
            area,
            0.0,
            Stroke::new(1.0, visuals.text_color()),
            StrokeKind::Outside,
        );
        // Axes: five labelled ticks each, the ranges' ends included, and the names.
        let (xr, yr) = (plane.x_range, plane.y_range);
        let text = visuals.text_color();
        let font = egui::FontId::proportional(12.0);
        for k in 0..=AXIS_TICKS {
            let t = k as f32 / AXIS_TICKS as f32;
            let v = xr[0] + (xr[1] - xr[0]) * f64::from(t);
            let align = match k {
                0 => egui::Align2::LEFT_TOP,
                AXIS_TICKS => egui::Align2::RIGHT_TOP,
                _ => egui::Align2::CENTER_TOP,
            };
            let at = Pos2::new(area.left() + t * area.width(), area.bottom() + 4.0);
            painter.line_segment([at - vec2(0.0, 4.0), at], Stroke::new(1.0, text));
            painter.text(at, align, number_short(v), font.clone(), text);
            let v = yr[0] + (yr[1] - yr[0]) * f64::from(t);
            let at = Pos2::new(area.left() - 4.0, area.bottom() - t * area.height());
            painter.line_segment([at, at + vec2(4.0, 0.0)], Stroke::new(1.0, text));
            // The middle one leaves its place to the axis's name.
            if k != AXIS_TICKS / 2 {
                painter.text(
                    at,
                    egui::Align2::RIGHT_CENTER,
                    number_short(v),
                    font.clone(),
                    text,
                );
            }
        }
        painter.text(
            area.center_bottom() + vec2(0.0, 20.0),
            egui::Align2::CENTER_TOP,
            axis_label(&plane.x),
            font.clone(),
            text,
        );
        painter.text(
            area.left_center() - vec2(8.0, 0.0),
            egui::Align2::RIGHT_CENTER,
            axis_label(&plane.y),
            font,
            text,
        );
        // The nominal point.
        let to_screen = |vx: f64, vy: f64| {
            Pos2::new(
                area.min.x + ((vx - xr[0]) / (xr[1] - xr[0])) as f32 * area.width(),
                area.max.y - ((vy - yr[0]) / (yr[1] - yr[0])) as f32 * area.height(),
            )
        };
        let (nx, ny) = nominal(&map.system, &plane.x, &plane.y);
        if let (Some(nx), Some(ny)) = (nx, ny) {
            let p = to_screen(nx, ny);
            let ink = crate::ui::ink(&visuals);
            painter.circle_stroke(p, 6.0, Stroke::new(2.0, ink));
            painter.line_segment(
                [p - vec2(9.0, 0.0), p + vec2(9.0, 0.0)],
                Stroke::new(1.0, ink),
            );
            painter.line_segment(
                [p - vec2(0.0, 9.0), p + vec2(0.0, 9.0)],
                Stroke::new(1.0, ink),
            );
        }
        if figure {
            return None;
        }
        let at = response.hover_pos().filter(|p| area.contains(*p));
        let value_at = |p: Pos2| {
            let fx = ((p.x - area.min.x) / area.width()) as f64;
            let fy = ((area.max.y - p.y) / area.height()) as f64;
            (
                (xr[0] + fx * (xr[1] - xr[0])).clamp(xr[0], xr[1]),
                (yr[0] + fy * (yr[1] - yr[0])).clamp(yr[0], yr[1]),
            )
        };
        if let Some(p) = at {
            let i = (((p.x - area.min.x) / cell.x) as usize).min(n - 1);
            let j = (((area.max.y - p.y) / cell.y) as usize).min(n - 1);
            let (vx, vy) = value_at(p);
            let text = hover_text(
                map,
                plane.x.as_str(),
                plane.y.as_str(),
                i,
                j,
                xr,
                yr,
                (vx, vy),
            );
            response.clone().on_hover_text_at_pointer(text);
        }
        ui.label("click the map to move the nominal values there (an edit: Ctrl+Z undoes it)");
        egui::CollapsingHeader::new("what the map rests on")
            .show(ui, |ui| {
                for line in &plane.rests_on {
                    ui.label(format!("• {line}"));
                }
                ui.label(format!("• {}", plane.rate_tolerance));
            })
            .header_response
            .on_hover_text("what each verdict and rate is a statement about");
        let clicked = response
            .clicked()
            .then(|| response.interact_pointer_pos())
            .flatten();
        clicked.filter(|p| area.contains(*p)).map(|p| {
            let (vx, vy) = value_at(p);
            MoveNominal {
                x: (plane.x.clone(), vx),
                y: (plane.y.clone(), vy),
            }
        })
    }
}

/// An axis's name as shown (c̄ for `c_bar`).
fn axis_label(name: &str) -> String {
    if name == C_BAR {
        "c̄".into()
    } else {
        name.into()
    }
}

/// The nominal values of the two axes in `sys` (c̄ for `c_bar`).
fn nominal(sys: &System, x: &str, y: &str) -> (Option<f64>, Option<f64>) {
    let value = |k: &str| {
        if k == C_BAR {
            Some(sys.c_bar())
        } else {
            sys.scenario.params.get(k).map(|p| p.value)
        }
    };
    (value(x), value(y))
}

/// A cell's colour: green shaded by its proved rate (darker: faster), red, grey.
fn colour(v: Verdict, rate: Option<f64>, best: f64) -> Color32 {
    match v {
        Verdict::Certified => {
            let t = rate.map_or(0.0, |r| (r / best.max(1e-300)).clamp(0.0, 1.0)) as f32;
            Color32::from_rgb(
                (170.0 - 140.0 * t) as u8,
                (225.0 - 85.0 * t) as u8,
                (170.0 - 130.0 * t) as u8,
            )
        }
        Verdict::Counterexample => Color32::from_rgb(205, 60, 55),
        Verdict::Undecided => Color32::from_gray(150),
    }
}

fn legend(ui: &mut egui::Ui) {
    ui.horizontal_wrapped(|ui| {
        for (c, what) in [
            (
                colour(Verdict::Certified, Some(0.0), 1.0),
                "certified (slow rate)",
            ),
            (
                colour(Verdict::Certified, Some(1.0), 1.0),
                "certified (the map's fastest proved rate)",
            ),
            (
                colour(Verdict::Counterexample, None, 1.0),
                "refuted (a counterexample)",
            ),
            (
                colour(Verdict::Undecided, None, 1.0),
                "undecided within the budget",
            ),
        ] {
            let (r, _) = ui.allocate_exact_size(vec2(12.0, 12.0), Sense::hover());
            ui.painter().rect_filled(r, 0.0, c);
            ui.label(what);
        }
        ui.label("blank: not decided yet; ◎ the nominal point");
    });
}

/// What hovering cell (i, j) tells: its box, verdict, rate and witness.
#[allow(clippy::too_many_arguments)]
fn hover_text(
    map: &SweepMap,
    x: &str,
    y: &str,
    i: usize,
    j: usize,
    xr: [f64; 2],
    yr: [f64; 2],
    at: (f64, f64),
) -> String {
    let n = map.spec.cells;
    let edge = |r, k| crate::core::verify::sweep::edge(r, k, n);
    let mut s = format!(
        "{} ∈ [{}, {}], {} ∈ [{}, {}]\n",
        axis_label(x),
        number_short(edge(xr, i)),
        number_short(edge(xr, i + 1)),
        axis_label(y),
        number_short(edge(yr, j)),
        number_short(edge(yr, j + 1))
    );
    match map.cells.get(j * n + i).and_then(Option::as_ref) {
        None => s.push_str("not decided yet"),
        Some(c) => {
            s.push_str(match c.verdict {
                Verdict::Certified => {
                    "certified: conditions 1–3 proved for every value in the cell"
                }
                Verdict::Counterexample => "refuted: a condition provably fails in the cell",
                Verdict::Undecided => "undecided within the budget",
            });
            if let Some(r) = c.rate {
                let gap = c.rate_gap.unwrap_or(0.0);
                s.push_str(&format!(
                    "\nproved rate ≥ {} (the true rate is at most {} above it)",
                    number_short(r),
                    number_short(gap)
                ));
            }
            if let Some(ce) = &c.counterexample {
                let states = &map.system.scenario.states;
                let xs: Vec<String> = states
                    .iter()
                    .zip(&ce.x)
                    .map(|(k, v)| format!("{k} = {}", number_short(*v)))
                    .collect();
                let ps: Vec<String> = map
                    .system
                    .uncertain_params()
                    .iter()
                    .zip(&ce.params)
                    .map(|((k, _, _), v)| format!("{k} = {}", number_short(*v)))
                    .collect();
                s.push_str(&format!(
                    "\nwitness: condition {} fails at {} with {}",
                    ce.condition,
                    xs.join(", "),
                    ps.join(", ")
                ));
            }
        }
    }
    s.push_str(&format!(
        "\nclick: nominal {} = {}, {} = {}",
        axis_label(x),
        number_short(at.0),
        axis_label(y),
        number_short(at.1)
    ));
    s
}
