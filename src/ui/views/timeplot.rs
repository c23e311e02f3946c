//! Time plots of the selected pair: x(t), u(t) and H(t) stacked on one time axis, with
//! crossings (grey lines) and sliding (orange: entry/exit lines, the thick part of H(t) on
//! Σ) marked. x is drawn solid, y dashed.

use std::sync::Arc;

use egui::Color32;
use egui_plot::{HLine, Legend, Line, LineStyle, Plot, PlotBounds, VLine};

use crate::core::sim::{EventKind, Mode, Trajectory};
use crate::ui::Model;
use crate::ui::PairResult;
use crate::ui::colormap::colours;
use crate::ui::plotctl::{Axes, AxisRoom, follow_bounds, nice_range, ranges};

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
        // Room above each plot for half its top y label.
        let top = ui.text_style_height(&egui::TextStyle::Body) / 2.0;
        let avail = ui.available_height() - 3.0 * (ui.spacing().item_spacing.y + top);
        let h = (avail / 3.0).max(80.0);
        let link = egui::Id::unique("time-axis");
        let (cx, cy) = colours(index);
        let show_y = self.show_y;
        let sc = &p.system.scenario;
        let panels: [(&str, &str); 3] =
            [("time-x", "state"), ("time-u", "input u"), ("time-h", "H")];
        let mut who: Vec<(&str, &Trajectory, Color32, bool, &[f64])> =
            vec![("x", &p.x, cx, false, &p.h[0])];
        if show_y {
            who.push(("y", &p.y, cy, true, &p.h[1]));
        }
        let plots: Vec<Vec<Series>> = (0..3)
            .map(|k| {
                who.iter()
                    .flat_map(|&(name, tr, colour, dashed, hs)| {
                        series(k, name, tr, hs, sc, p.system.n, p.system.m)
                            .into_iter()
                            .enumerate()
                            .map(move |(i, (label, pts))| Series {
                                label,
                                pts,
                                // One hue per trajectory, lighter for later components.
                                colour: shade(colour, i),
                                dashed,
                                component: i,
                            })
                    })
                    .collect()
            })
            .collect();
        // One time axis: the same t range, and the same y-axis width, for the three plots.
        let t_range = who
            .iter()
            .flat_map(|w| w.1.t.iter())
            .fold([f64::INFINITY, f64::NEG_INFINITY], |[a, b], t| {
                [a.min(*t), b.max(*t)]
            });
        let t_range = if t_range[0] < t_range[1] {
            t_range
        } else {
            [t_range[0].min(0.0), t_range[0].max(0.0) + 1.0]
        };
        let homes: Vec<PlotBounds> = plots
            .iter()
            .enumerate()
            .map(|(k, list)| {
                let (lo, hi) = list
                    .iter()
                    .flat_map(|s| s.pts.iter())
                    .filter(|q| q[1].is_finite())
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| {
                        (a.min(q[1]), b.max(q[1]))
                    });
                // H(t) always shows Σ (H = 0).
                let (lo, hi) = if k == 2 {
                    (lo.min(0.0), hi.max(0.0))
                } else {
                    (lo, hi)
                };
                let [lo, hi] = nice_range(lo, hi);
                PlotBounds::from_min_max([t_range[0], lo], [t_range[1], hi])
            })
            .collect();
        let axes: Vec<Axes> = panels
            .iter()
            .enumerate()
            .map(|(k, (_, label))| {
                if k == 2 {
                    Axes::new("t (s)", *label)
                } else {
                    // The time axis is labelled once, under the last plot.
                    Axes::new("", *label).shared_x()
                }
            })
            .collect();
        let rooms: Vec<AxisRoom> = (0..3)
            .map(|k| axes[k].room(ui, ranges(&homes[k]), egui::vec2(ui.available_width(), h)))
            .collect();
        let y_width = rooms.iter().map(|r| r.y_width).fold(0.0, f32::max);
        // Data areas of one height: the last plot is taller by its time labels and title.
        let frame = ((avail - rooms.iter().map(|r| r.x_height).sum::<f32>()) / 3.0).max(50.0);
        for (k, (id, _)) in panels.into_iter().enumerate() {
            let room = AxisRoom {
                y_width,
                top,
                ..rooms[k]
            };
            ui.add_space(top);
            let resp = axes[k]
                .apply(Plot::new(id), room)
                .height(frame + room.x_height)
                .link_axis(link, [true, false])
                .link_cursor(link, [true, false])
                .legend(Legend::default().position(egui_plot::Corner::RightTop))
                .show(ui, |pui| {
                    follow_bounds(pui, id, homes[k], figure);
                    for s in &plots[k] {
                        pui.line(
                            Line::new(s.label.clone(), s.pts.clone())
                                .color(s.colour)
                                .style(line_style(s.dashed, s.component))
                                .width(1.8),
                        );
                    }
                    for &(name, tr, _, _, hs) in &who {
                        if k == 2 {
                            sliding_runs(pui, tr, hs);
                        }
                        // The events in the first plot's legend only.
                        events(pui, tr, name, k == 0);
                    }
                    if k == 2 {
                        pui.hline(HLine::new("Σ: H = 0", 0.0).color(Color32::GRAY).width(1.0));
                    }
                });
            axes[k].paint(ui, id, &resp.transform, room);
        }
    }
}

/// One line of a time plot.
struct Series {
    label: String,
    pts: Vec<[f64; 2]>,
    colour: Color32,
    /// y(t) (dashed) rather than x(t).
    dashed: bool,
    /// Which state or input: each its own dash pattern.
    component: usize,
}

/// The lines of plot `k` (0: states, 1: inputs, 2: H) for one trajectory.
fn series(
    k: usize,
    who: &str,
    tr: &Trajectory,
    hs: &[f64],
    sc: &crate::core::model::scenario::Scenario,
    n: usize,
    m: usize,
) -> Vec<(String, Vec<[f64; 2]>)> {
    match k {
        0 => (0..n)
            .map(|i| {
                let pts =
                    tr.t.iter()
                        .zip(&tr.states)
                        .map(|(t, s)| [*t, s[i]])
                        .collect();
                (format!("{who}: {}", sc.states[i]), pts)
            })
            .collect(),
        1 => (0..m)
            .map(|j| {
                let pts = tr.t.iter().zip(&tr.u).map(|(t, u)| [*t, u[j]]).collect();
                (format!("{who}: u{}", j + 1), pts)
            })
            .collect(),
        _ => vec![(
            format!("{who}: H"),
            tr.t.iter().zip(hs).map(|(t, h)| [*t, *h]).collect(),
        )],
    }
}

/// x(t)'s first component solid, y(t)'s dashed; later components dotted or with longer
/// dashes, so that x1 and x2 of one trajectory never share a line style.
pub fn line_style(dashed: bool, component: usize) -> LineStyle {
    match (dashed, component % 3) {
        (false, 0) => LineStyle::Solid,
        (false, 1) => LineStyle::dotted_dense(),
        (false, _) => LineStyle::dashed_loose(),
        (true, 0) => LineStyle::dashed_dense(),
        (true, 1) => LineStyle::Dotted { spacing: 9.0 },
        (true, _) => LineStyle::Dashed { length: 18.0 },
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
fn events(pui: &mut egui_plot::PlotUi<'_>, tr: &Trajectory, who: &str, legend: bool) {
    for e in &tr.events {
        let (name, colour) = if e.kind == EventKind::Crossing {
            (format!("{who} crosses Σ"), Color32::from_gray(120))
        } else {
            (format!("{who}: sliding starts/ends"), SLIDING)
        };
        let name = if legend { name } else { String::new() };
        pui.vline(
            VLine::new(name, e.t)
                .color(colour)
                .width(1.2)
                .style(LineStyle::dashed_loose()),
        );
    }
}
