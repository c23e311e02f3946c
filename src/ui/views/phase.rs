//! The phase portrait: the vector field (open or closed loop), nullclines, equilibria with
//! their eigenvalues, Σ classified (crossing / attractive sliding / repulsive sliding), and
//! the launched trajectory pair with sliding segments and events marked. Click to launch.

use egui::Color32;
use egui_plot::{Arrows, Legend, Line, LineStyle, MarkerShape, Plot, PlotBounds, Points};

use crate::ui::plotctl::{Axes, PlotState, ranges};

use std::sync::Arc;

use crate::core::analysis::{SigmaKind, Slice, closed_field};
use crate::core::model::system::{Field, System};
use crate::core::sim::{EventKind, Mode, Trajectory};
use crate::jobs::analysis::Analysis;
use crate::ui::Model;

/// Colours of the Σ classes.
pub const CROSSING: Color32 = Color32::from_rgb(120, 120, 120);
/// Attractive sliding.
pub const SLIDING: Color32 = Color32::from_rgb(0, 150, 60);
/// Repulsive sliding.
pub const REPULSIVE: Color32 = Color32::from_rgb(210, 30, 30);

/// Phase-portrait settings.
#[derive(serde::Deserialize, serde::Serialize)]
#[serde(default)]
pub struct PhaseView {
    /// Show the closed-loop field (else open loop).
    pub closed_loop: bool,
    /// Draw nullclines.
    pub nullclines: bool,
    #[serde(skip)]
    plot: PlotState,
    /// Where the view was laid out last frame: its area and the readout lines under the
    /// plot (what a test checks fits).
    #[serde(skip)]
    pub layout: Option<(egui::Rect, Vec<egui::Rect>)>,
}

impl Default for PhaseView {
    fn default() -> Self {
        Self {
            closed_loop: true,
            nullclines: true,
            plot: PlotState::default(),
            layout: None,
        }
    }
}

fn trajectory_lines(
    pui: &mut egui_plot::PlotUi<'_>,
    t: &Trajectory,
    ax: usize,
    ay: usize,
    name: &str,
    color: Color32,
    ink: Color32,
) {
    let pts: Vec<[f64; 2]> = t.states.iter().map(|s| [s[ax], s[ay]]).collect();
    pui.line(Line::new(name, pts.clone()).color(color).width(2.0));
    // Sliding segments, thicker.
    let mut run: Vec<[f64; 2]> = Vec::new();

    for (p, m) in pts.iter().zip(&t.modes) {
        if *m == Mode::Sliding {
            run.push(*p);
        } else if !run.is_empty() {
            pui.line(
                Line::new("sliding on Σ", std::mem::take(&mut run))
                    .color(Color32::from_rgb(255, 140, 0))
                    .width(5.0),
            );
        }
    }
    if !run.is_empty() {
        pui.line(
            Line::new("sliding on Σ", run)
                .color(Color32::from_rgb(255, 140, 0))
                .width(5.0),
        );
    }
    if let Some(first) = pts.first() {
        pui.points(
            Points::new("", vec![*first])
                .radius(5.0)
                .color(color)
                .shape(MarkerShape::Circle)
                .filled(true),
        );
    }
    let crossings: Vec<[f64; 2]> = t
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Crossing)
        .map(|e| [e.state[ax], e.state[ay]])
        .collect();
    let slides: Vec<[f64; 2]> = t
        .events
        .iter()
        .filter(|e| e.kind != EventKind::Crossing)
        .map(|e| [e.state[ax], e.state[ay]])
        .collect();
    if !crossings.is_empty() {
        pui.points(
            Points::new("crossing events", crossings)
                .radius(4.0)
                .shape(MarkerShape::Cross)
                .color(ink),
        );
    }
    if !slides.is_empty() {
        pui.points(
            Points::new("sliding start/end", slides)
                .radius(4.0)
                .shape(MarkerShape::Square)
                .color(Color32::from_rgb(255, 140, 0)),
        );
    }
}

impl PhaseView {
    /// Draws the portrait with its controls; returns the clicked state (full vector) to
    /// launch a pair from.
    pub fn ui(&mut self, ui: &mut egui::Ui, model: &mut Model) -> Option<Vec<f64>> {
        self.show(ui, model, false)
    }

    /// Draws the portrait as a figure (no controls, the bounds on screen).
    pub fn figure(&mut self, ui: &mut egui::Ui, model: &mut Model) {
        let _ = self.show(ui, model, true);
    }

    fn show(&mut self, ui: &mut egui::Ui, model: &mut Model, figure: bool) -> Option<Vec<f64>> {
        let Some(an) = model.analysis.clone() else {
            crate::ui::working(ui);
            return None;
        };
        let sys = Arc::clone(&an.system);
        let names = &sys.scenario.states;
        if !figure {
            crate::ui::stale_marker(ui, model, &sys);
        }
        let slice = an.slice.clone();
        let (ax, ay) = (slice.ax, slice.ay);
        let home = PlotBounds::from_min_max([slice.x[0], slice.y[0]], [slice.x[1], slice.y[1]]);
        let title = if self.closed_loop {
            "closed-loop field (F⁺ on S⁺, F⁻ on S⁻)"
        } else {
            "open-loop field f"
        };
        if figure {
            ui.strong(title);
        } else {
            ui.horizontal_wrapped(|ui| {
                ui.strong(title);
                ui.separator();
                ui.checkbox(&mut self.closed_loop, "closed loop");
                ui.checkbox(&mut self.nullclines, "nullclines");
                self.plot.controls_ui(ui, home);
                ui.label("click: launch a pair");
            });
        }
        let (origins, tips) = field_arrows(&sys, &slice, self.closed_loop);
        let set = self.plot.bounds(&an, home, figure);
        let show_null = self.nullclines;
        let ink = crate::ui::ink(ui.visuals());
        // Every visible pair of this system, in its list colours.
        let pairs: Vec<(usize, crate::ui::PairResult)> = model
            .pairs
            .list
            .iter()
            .enumerate()
            .filter(|(_, p)| p.visible && Arc::ptr_eq(&p.result.system, &sys))
            .map(|(k, p)| (k, p.result.clone()))
            .collect();
        let tube = disturbance_tube(model, &sys, ax, ay);
        let area = ui.max_rect();
        // The lines under the plot: why the selected pair stopped (wrapped), and the hover
        // readout; the plot leaves them their room.
        let selected = model
            .pair()
            .filter(|p| Arc::ptr_eq(&p.system, &sys))
            .map(|pr| {
                crate::ui::plain(&format!(
                    "selected pair: x: {} · y: {}",
                    pr.x.termination.message, pr.y.termination.message
                ))
            });
        let reserve = if figure {
            0.0
        } else {
            let width = ui.available_width();
            let body = egui::TextStyle::Body.resolve(ui.style());
            let selected_height = selected.as_ref().map_or(0.0, |t| {
                ui.fonts_mut(|f| f.layout(t.clone(), body, Color32::BLACK, width))
                    .size()
                    .y
            });
            let small = ui.text_style_height(&egui::TextStyle::Small);
            selected_height + 2.0 * small + 3.0 * ui.spacing().item_spacing.y
        };
        let plot_height = (ui.available_height() - reserve).max(120.0);
        let axes = Axes::new(names[ax].clone(), names[ay].clone());
        let estimate = set.or(self.plot.last()).unwrap_or(home);
        let room = axes.room(
            ui,
            ranges(&estimate),
            egui::vec2(ui.available_width(), plot_height),
        );
        let resp = axes
            .apply(Plot::new("phase"), room)
            .height(plot_height)
            .legend(Legend::default().position(egui_plot::Corner::RightTop))
            .show(ui, |pui| {
                if let Some(b) = set {
                    pui.set_plot_bounds(b);
                }
                pui.arrows(
                    Arrows::new("vector field", origins, tips).color(Color32::from_gray(150)),
                );
                if show_null {
                    draw_nullclines(pui, &an, names, ax, ay);
                }
                draw_sigma(pui, &an);
                draw_equilibria(pui, &an, ink);
                if let Some((path, balls)) = &tube {
                    draw_tube(pui, path, balls);
                }
                for (k, pr) in &pairs {
                    let (cx, cy) = crate::ui::colormap::colours(*k);
                    let tag = if *k == 0 {
                        String::new()
                    } else {
                        format!(" #{}", k + 1)
                    };
                    trajectory_lines(pui, &pr.x, ax, ay, &format!("x(t){tag}"), cx, ink);
                    trajectory_lines(pui, &pr.y, ax, ay, &format!("y(t){tag}"), cy, ink);
                }
                pui.pointer_coordinate()
            });
        axes.paint(ui, "phase", &resp.transform, room);
        if figure {
            return None;
        }
        self.plot.shown(*resp.transform.bounds());
        let mut readout = Vec::new();
        if let Some(p) = resp.inner.filter(|_| resp.response.hovered()) {
            let b = resp.transform.bounds();
            let traj = pairs.iter().flat_map(|(k, pr)| {
                let tag = if *k == 0 {
                    String::new()
                } else {
                    format!(" #{}", k + 1)
                };
                [(format!("x(t){tag}"), &pr.x), (format!("y(t){tag}"), &pr.y)]
            });
            let scale = [b.width().max(1e-300), b.height().max(1e-300)];
            if let Some((name, i, tr)) = nearest_sample(traj, (ax, ay), [p.x, p.y], scale) {
                let r = ui.add(
                    egui::Label::new(
                        egui::RichText::new(sample_readout(&name, tr, i, names, (ax, ay)))
                            .monospace()
                            .small(),
                    )
                    .wrap(),
                );
                readout.push(r.rect);
            }
        }
        if let Some(text) = selected {
            readout.push(ui.add(egui::Label::new(text).wrap()).rect);
        }
        self.layout = Some((area, readout));
        if resp.response.clicked()
            && let Some(p) = resp.inner
        {
            // To the digits a click can mean: a thousandth of the plot's span.
            let b = resp.transform.bounds();
            let mut x = slice.base.clone();
            x[ax] = round_to_span(p.x, b.width());
            x[ay] = round_to_span(p.y, b.height());
            return Some(x);
        }
        None
    }
}

/// `v` rounded to the power of ten at or below a thousandth of `span` (4.949105… on a plot
/// 20 wide reads 4.95).
pub fn round_to_span(v: f64, span: f64) -> f64 {
    if !(span.is_finite() && span > 0.0 && v.is_finite()) {
        return v;
    }
    let e = (span / 1000.0).log10().floor() as i32;
    // Dividing by a power of ten (not multiplying by its inverse) keeps 4.95 exact.
    let r = if e < 0 {
        let k = 10f64.powi(-e);
        (v * k).round() / k
    } else {
        let k = 10f64.powi(e);
        (v / k).round() * k
    };
    r + 0.0
}

/// The trajectory sample nearest to `at` in the plotted plane (distances relative to the
/// plot's `scale`), if one is within 3% of it: the trajectory's name, the sample's index and
/// the trajectory.
fn nearest_sample<'a>(
    trajectories: impl Iterator<Item = (String, &'a Trajectory)>,
    (ax, ay): (usize, usize),
    at: [f64; 2],
    scale: [f64; 2],
) -> Option<(String, usize, &'a Trajectory)> {
    let mut best: Option<(f64, String, usize, &Trajectory)> = None;
    for (name, tr) in trajectories {
        for (i, s) in tr.states.iter().enumerate() {
            let d = ((s[ax] - at[0]) / scale[0]).hypot((s[ay] - at[1]) / scale[1]);
            if d < 0.03 && best.as_ref().is_none_or(|b| d < b.0) {
                best = Some((d, name.clone(), i, tr));
            }
        }
    }
    best.map(|(_, name, i, tr)| (name, i, tr))
}

/// What the hover says about a trajectory sample: its time, the plotted states and the
/// states off the slice (a trajectory of n > 2 states is drawn as its projection).
fn sample_readout(
    name: &str,
    tr: &Trajectory,
    i: usize,
    names: &[String],
    (ax, ay): (usize, usize),
) -> String {
    let s = &tr.states[i];
    let value = |k: usize| format!("{} = {:.4}", names[k], s[k]);
    let off: Vec<String> = (0..s.len())
        .filter(|&k| k != ax && k != ay)
        .map(value)
        .collect();
    let mut text = format!("{name} at t = {:.4}: {}, {}", tr.t[i], value(ax), value(ay));
    if !off.is_empty() {
        text += &format!("; off the slice: {}", off.join(", "));
    }
    text
}

/// The boundary of the ball of radius r around c in the plotted plane: a diamond (1-norm),
/// a circle (2-norm) or a square (∞-norm).
fn ball(kind: &crate::core::model::measure::NormKind, c: [f64; 2], r: f64) -> Vec<[f64; 2]> {
    use crate::core::model::measure::NormKind;
    match kind {
        NormKind::One => vec![
            [c[0] + r, c[1]],
            [c[0], c[1] + r],
            [c[0] - r, c[1]],
            [c[0], c[1] - r],
            [c[0] + r, c[1]],
        ],
        NormKind::Inf => crate::ui::plotctl::rectangle([c[0] - r, c[0] + r], [c[1] - r, c[1] + r]),
        NormKind::Two => (0..=48)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 48.0;
                [c[0] + r * a.cos(), c[1] + r * a.sin()]
            })
            .collect(),
    }
}

/// The field's direction on a 21×21 grid of the slice: arrows of equal screen length,
/// as (origins, tips).
fn field_arrows(sys: &System, slice: &Slice, closed_loop: bool) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let (ax, ay) = (slice.ax, slice.ay);
    let k = 21;
    let mut ev = sys.evaluator();
    let (mut dx, mut u) = (vec![0.0; sys.n], vec![0.0; sys.m]);
    let (cw, chh) = (
        (slice.x[1] - slice.x[0]) / k as f64,
        (slice.y[1] - slice.y[0]) / k as f64,
    );
    let mut origins = Vec::with_capacity(k * k);
    let mut tips = Vec::with_capacity(k * k);
    for iy in 0..k {
        for ix in 0..k {
            let mut x = slice.base.clone();
            x[ax] = slice.x[0] + (ix as f64 + 0.5) * cw;
            x[ay] = slice.y[0] + (iy as f64 + 0.5) * chh;
            if closed_loop {
                closed_field(&mut ev, &x, &mut dx, &mut u);
            } else {
                ev.field(Field::Open, &x, &mut dx, &mut u);
            }
            let (vx, vy) = (dx[ax] / cw, dx[ay] / chh);
            let len = vx.hypot(vy);
            if !len.is_finite() || len == 0.0 {
                continue;
            }
            let s = 0.8 / len;
            origins.push([x[ax] - 0.5 * vx * s * cw, x[ay] - 0.5 * vy * s * chh]);
            tips.push([x[ax] + 0.5 * vx * s * cw, x[ay] + 0.5 * vy * s * chh]);
        }
    }
    (origins, tips)
}

/// A path in the plotted plane.
type Polyline = Vec<[f64; 2]>;

/// The selected pair's disturbed x and the tube's balls around y at a dozen times (drawn
/// for the unweighted norms, whose balls are the plane's).
fn disturbance_tube(
    model: &Model,
    sys: &Arc<System>,
    ax: usize,
    ay: usize,
) -> Option<(Polyline, Vec<Polyline>)> {
    model
        .pair()
        .filter(|p| Arc::ptr_eq(&p.system, sys))
        .and_then(|p| Some((p, p.disturbed.as_ref()?)))
        .map(|(p, d)| {
            let path: Vec<[f64; 2]> = d.x.states.iter().map(|s| [s[ax], s[ay]]).collect();
            let balls = if sys.norm.is_weighted() {
                Vec::new()
            } else {
                let step = (d.tube.len() / 12).max(1);
                (0..d.tube.len())
                    .step_by(step)
                    .map(|i| {
                        ball(
                            &sys.norm.kind,
                            [p.y.states[i][ax], p.y.states[i][ay]],
                            d.tube[i],
                        )
                    })
                    .collect()
            };
            (path, balls)
        })
}

/// The zero sets of the two plotted field components, dashed.
fn draw_nullclines(
    pui: &mut egui_plot::PlotUi<'_>,
    an: &Analysis,
    names: &[String],
    ax: usize,
    ay: usize,
) {
    for (c, lines) in an.nullclines.iter().enumerate() {
        let name = format!("nullcline {}' = 0", names[if c == 0 { ax } else { ay }]);
        let color = if c == 0 {
            Color32::from_rgb(90, 90, 200)
        } else {
            Color32::from_rgb(160, 90, 160)
        };
        for l in lines {
            pui.line(
                Line::new(name.clone(), l.clone())
                    .color(color)
                    .style(LineStyle::dashed_dense())
                    .width(1.2),
            );
        }
    }
}

/// Σ coloured by what the flow does there (crossing, attractive or repulsive sliding).
fn draw_sigma(pui: &mut egui_plot::PlotUi<'_>, an: &Analysis) {
    // Σ by class.
    for (line, kinds) in an.sigma.iter().zip(&an.sigma_kind) {
        let mut start = 0;
        for i in 1..=line.len() {
            if i == line.len() || kinds[i] != kinds[start] {
                let seg: Vec<[f64; 2]> = line[start..(i + 1).min(line.len())].to_vec();
                let (name, color) = match kinds[start] {
                    SigmaKind::Crossing => ("Σ crossing", CROSSING),
                    SigmaKind::AttractiveSliding => ("Σ attractive sliding", SLIDING),
                    SigmaKind::RepulsiveSliding => ("Σ repulsive sliding", REPULSIVE),
                };
                pui.line(Line::new(name, seg).color(color).width(3.0));
                start = i;
            }
        }
    }
}

/// The equilibria in the slice with their eigenvalues.
fn draw_equilibria(pui: &mut egui_plot::PlotUi<'_>, an: &Analysis, ink: Color32) {
    if an.equilibria.is_empty() {
        return;
    }
    let pts: Vec<[f64; 2]> = an.equilibria.iter().map(|(p, _)| *p).collect();
    pui.points(
        Points::new("equilibria", pts)
            .radius(6.0)
            .shape(MarkerShape::Asterisk)
            .color(ink),
    );
    for (p, eig) in &an.equilibria {
        let txt = eig
            .iter()
            .map(|(re, im)| {
                if *im == 0.0 {
                    format!("{re:.2}")
                } else {
                    format!("{re:.2}{:+.2}i", im)
                }
            })
            .collect::<Vec<_>>()
            .join(", ");
        pui.text(
            egui_plot::Text::new(
                "",
                egui_plot::PlotPoint::new(p[0], p[1]),
                format!("  λ = {txt}"),
            )
            .anchor(egui::Align2::LEFT_BOTTOM),
        );
    }
}

/// The disturbed trajectory and the tube's balls.
fn draw_tube(pui: &mut egui_plot::PlotUi<'_>, path: &[[f64; 2]], balls: &[Vec<[f64; 2]>]) {
    let purple = Color32::from_rgb(140, 40, 170);
    pui.line(
        Line::new("disturbed x(t)", path.to_vec())
            .color(purple)
            .width(1.8),
    );
    for b in balls {
        pui.line(
            Line::new("disturbance tube around y(t)", b.clone())
                .color(purple.gamma_multiply(0.6))
                .width(1.0),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hover_reads_the_off_slice_states_of_the_nearest_sample() {
        let sc = crate::core::model::shipped::shipped("cstr_consecutive");
        let sys = Arc::new(System::new(&sc).unwrap());
        let pr = crate::ui::simulate_pair(&sys, [&[0.2, 0.3, 2.5], &[0.6, 1.0, 1.0]], 2.0, false);
        let (ax, ay) = (0, 2);
        let i = pr.x.states.len() / 2;
        let s = pr.x.states[i].clone();
        let traj = [("x(t)".to_string(), &pr.x), ("y(t)".to_string(), &pr.y)];
        let at = [s[ax] + 1e-4, s[ay]];
        let (name, j, tr) =
            nearest_sample(traj.iter().cloned(), (ax, ay), at, [1.0, 3.0]).expect("a sample");
        assert_eq!(name, "x(t)");
        let d = |k: usize| (tr.states[k][ax] - at[0]).hypot((tr.states[k][ay] - at[1]) / 3.0);
        assert!(d(j) <= d(i), "the nearest sample");
        let text = sample_readout(&name, tr, j, &sc.states, (ax, ay));
        assert!(
            text.contains(&format!("off the slice: x2 = {:.4}", tr.states[j][1])),
            "{text}"
        );
        // Far from every trajectory: nothing.
        assert!(nearest_sample(traj.iter().cloned(), (ax, ay), [50.0, 50.0], [1.0, 3.0]).is_none());
    }
}
