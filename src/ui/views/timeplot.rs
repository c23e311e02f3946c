//! Time plots of the selected pair: x(t), u(t) and H(t) stacked on one time axis, with
//! crossings (grey lines) and sliding (orange: entry/exit lines, the thick part of H(t) on
//! Σ) marked. x is drawn solid, y dashed.

use std::sync::Arc;

use egui::Color32;
use egui_plot::{HLine, Legend, Line, LineStyle, Plot, VLine};

use crate::core::sim::{EventKind, Mode, Trajectory};
use crate::ui::Model;
use crate::ui::PairResult;
use crate::ui::colormap::colours;

/// Sliding, as in the phase portrait.
const SLIDING: Color32 = Color32::from_rgb(255, 140, 0);

/// Time-plot settings.
#[derive(serde::Deserialize, serde::Serialize)]
#[serde(default)]
pub struct TimeView {
    /// Draw y(t) beside x(t).
    pub show_y: bool,
}

impl Default for TimeView {
    fn default() -> Self {
        Self { show_y: true }
    }
}

impl TimeView {
    /// Draws the three plots for the selected pair, with controls.
    pub fn ui(&mut self, ui: &mut egui::Ui, model: &Model) {
        self.show(ui, model, false);
    }

    /// The plots as a figure.
    pub fn figure(&mut self, ui: &mut egui::Ui, model: &Model) {
        self.show(ui, model, true);
    }

    fn show(&mut self, ui: &mut egui::Ui, model: &Model, figure: bool) {
        let Some(sel) = model.pairs.selected() else {
            ui.label("no pair selected: add one in the pairs panel or click the phase portrait");
            return;
        };
        let p = &sel.result;
        let index = model.pairs.index_of(sel.id).unwrap_or(0);
        if !figure {
            if !model
                .system
                .as_ref()
                .is_some_and(|s| Arc::ptr_eq(s, &p.system))
            {
                ui.colored_label(
                    ui.visuals().warn_fg_color,
                    "updating… (the previous system's pair)",
                );
            }
            ui.horizontal(|ui| {
                ui.strong(pair_title(p));
                ui.separator();
                ui.checkbox(&mut self.show_y, "y(t) too");
            });
        } else {
            ui.strong(pair_title(p));
        }
        let h = (ui.available_height() / 3.0 - 4.0).max(80.0);
        let link = egui::Id::unique("time-axis");
        let (cx, cy) = colours(index);
        let show_y = self.show_y;
        let sc = &p.system.scenario;
        let panels: [(&str, &str); 3] =
            [("time-x", "state"), ("time-u", "input u"), ("time-h", "H")];
        for (k, (id, label)) in panels.into_iter().enumerate() {
            Plot::new(id)
                .height(h)
                .link_axis(link, [true, false])
                .link_cursor(link, [true, false])
                .y_axis_label(label)
                .x_axis_label(if k == 2 { "t (s)" } else { "" })
                .legend(Legend::default().position(egui_plot::Corner::RightTop))
                .show(ui, |pui| {
                    for (who, tr, colour, dash, hs) in [
                        ("x", &p.x, cx, false, &p.h[0]),
                        ("y", &p.y, cy, true, &p.h[1]),
                    ] {
                        if who == "y" && !show_y {
                            continue;
                        }
                        let style = if dash {
                            LineStyle::dashed_dense()
                        } else {
                            LineStyle::Solid
                        };
                        let series: Vec<(String, Vec<[f64; 2]>)> = match k {
                            0 => (0..p.system.n)
                                .map(|i| {
                                    let pts =
                                        tr.t.iter()
                                            .zip(&tr.states)
                                            .map(|(t, s)| [*t, s[i]])
                                            .collect();
                                    (format!("{who}: {}", sc.states[i]), pts)
                                })
                                .collect(),
                            1 => (0..p.system.m)
                                .map(|j| {
                                    let pts =
                                        tr.t.iter().zip(&tr.u).map(|(t, u)| [*t, u[j]]).collect();
                                    (format!("{who}: u{}", j + 1), pts)
                                })
                                .collect(),
                            _ => vec![(
                                format!("{who}: H"),
                                tr.t.iter().zip(hs).map(|(t, h)| [*t, *h]).collect(),
                            )],
                        };
                        let n_series = series.len();
                        for (i, (name, pts)) in series.into_iter().enumerate() {
                            // One hue per trajectory, lighter for later components.
                            let c = if n_series > 1 {
                                shade(colour, i)
                            } else {
                                colour
                            };
                            pui.line(Line::new(name, pts).color(c).style(style).width(1.8));
                        }
                        if k == 2 {
                            sliding_runs(pui, tr, hs);
                        }
                        events(pui, tr, who);
                    }
                    if k == 2 {
                        pui.hline(HLine::new("Σ: H = 0", 0.0).color(Color32::GRAY).width(1.0));
                    }
                });
        }
    }
}

/// What the plots show, in words.
pub fn pair_title(p: &PairResult) -> String {
    let fmt = |v: &[f64]| {
        v.iter()
            .map(|x| crate::ui::number(*x))
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        "x₀ = ({}), y₀ = ({}){}",
        fmt(&p.starts[0]),
        fmt(&p.starts[1]),
        if p.backward { ", backward in time" } else { "" }
    )
}

fn shade(c: Color32, i: usize) -> Color32 {
    let f = 1.0 - 0.28 * (i.min(3) as f32);
    Color32::from_rgb(
        (c.r() as f32 * f + 255.0 * (1.0 - f) * 0.6) as u8,
        (c.g() as f32 * f + 255.0 * (1.0 - f) * 0.6) as u8,
        (c.b() as f32 * f + 255.0 * (1.0 - f) * 0.6) as u8,
    )
}

/// The sliding parts of H(t), thick.
fn sliding_runs(pui: &mut egui_plot::PlotUi<'_>, tr: &Trajectory, hs: &[f64]) {
    let mut run: Vec<[f64; 2]> = Vec::new();
    let flush = |pui: &mut egui_plot::PlotUi<'_>, run: &mut Vec<[f64; 2]>| {
        if !run.is_empty() {
            pui.line(
                Line::new("sliding on Σ", std::mem::take(run))
                    .color(SLIDING)
                    .width(5.0),
            );
        }
    };
    for ((t, m), h) in tr.t.iter().zip(&tr.modes).zip(hs) {
        if *m == Mode::Sliding {
            run.push([*t, *h]);
        } else {
            flush(pui, &mut run);
        }
    }
    flush(pui, &mut run);
}

/// Crossings as grey vertical lines, sliding entry/exit orange.
fn events(pui: &mut egui_plot::PlotUi<'_>, tr: &Trajectory, who: &str) {
    for e in &tr.events {
        let (name, colour) = if e.kind == EventKind::Crossing {
            (format!("{who} crosses Σ"), Color32::from_gray(120))
        } else {
            (format!("{who}: sliding starts/ends"), SLIDING)
        };
        pui.vline(
            VLine::new(name, e.t)
                .color(colour)
                .width(1.2)
                .style(LineStyle::dashed_loose()),
        );
    }
}
