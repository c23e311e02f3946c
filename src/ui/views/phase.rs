//! The phase portrait: the direction field (open or closed loop; arrows, streamlines),
//! nullclines, equilibria with their type, eigenvalues and eigenvectors, a saddle's
//! separatrices, Σ classified (crossing / attractive sliding / repulsive sliding), and the
//! launched trajectory pairs with sliding segments and events marked. A click launches a
//! pair forward and backward in time (or one way, as set).
//!
//! - [`field`] — the arrows and the streamlines;
//! - [`equilibria`] — the equilibria's markers, eigenvectors, hover text, and the
//!   separatrices' style.

pub mod equilibria;
pub mod field;
mod settings;

use egui::Color32;
use egui_plot::{Arrows, Legend, Line, LineStyle, MarkerShape, Plot, PlotBounds, Points};

use crate::ui::plotctl::{Axes, PlotState, ranges};

use std::sync::Arc;

use crate::core::analysis::SigmaKind;
use crate::core::analysis::linearization::linearize;
use crate::core::model::system::System;
use crate::core::sim::{EventKind, Mode, Trajectory};
use crate::jobs::analysis::Analysis;
use crate::jobs::pairs::Direction;
use crate::jobs::separatrices::Separatrices;
use crate::ui::Model;
use equilibria::Classified;
use field::{ArrowLength, Streamlines};

/// Colours of the Σ classes.
pub const CROSSING: Color32 = Color32::from_rgb(120, 120, 120);
/// Attractive sliding.
pub const SLIDING: Color32 = Color32::from_rgb(0, 150, 60);
/// Repulsive sliding.
pub const REPULSIVE: Color32 = Color32::from_rgb(210, 30, 30);
/// The legend's one entry for every pair but the selected one.
pub const OTHER_PAIRS: &str = "other pairs";

/// The hover cross-hair: a bright cyan no Σ class, pair, nullcline or manifold is drawn in.
pub const CROSSHAIR: Color32 = Color32::from_rgb(0, 220, 255);

/// The time one frame may spend on streamlines and separatrices (the rest waits for the
/// next frame).
const FRAME_BUDGET: std::time::Duration = std::time::Duration::from_millis(8);

/// Phase-portrait settings.
#[derive(serde::Deserialize, serde::Serialize)]
#[serde(default)]
pub struct PhaseView {
    /// Show the closed-loop field (else open loop).
    pub closed_loop: bool,
    /// Draw nullclines.
    pub nullclines: bool,
    /// Which way in time a click launches its pair.
    pub launch: Direction,
    /// Arrows of the direction field per axis (0: none).
    pub arrows: usize,
    /// The arrows' length: uniform or scaled by |f|.
    pub arrow_length: ArrowLength,
    /// Draw streamlines.
    pub streamlines: bool,
    /// Draw the saddles' separatrices.
    pub separatrices: bool,
    #[serde(skip)]
    plot: PlotState,
    /// Where the view was laid out last frame: its area and the readout lines under the
    /// plot (what a test checks fits).
    #[serde(skip)]
    pub layout: Option<(egui::Rect, Vec<egui::Rect>)>,
    /// What is drawn from the analysis on screen, computed once for it.
    #[serde(skip)]
    derived: Derived,
    #[serde(skip)]
    arrow_cache: field::ArrowCache,
    #[serde(skip)]
    streams: Streamlines,
    #[serde(skip)]
    manifolds: Separatrices,
}

impl Default for PhaseView {
    fn default() -> Self {
        Self {
            closed_loop: true,
            nullclines: true,
            launch: Direction::Both,
            arrows: 21,
            arrow_length: ArrowLength::Uniform,
            streamlines: false,
            separatrices: false,
            plot: PlotState::default(),
            layout: None,
            derived: Derived::default(),
            arrow_cache: field::ArrowCache::default(),
            streams: Streamlines::default(),
            manifolds: Separatrices::default(),
        }
    }
}

/// The nullclines (the analysis's, already without the "zeros" of a jump across Σ) and the
/// classified equilibria of one analysis.
#[derive(Default)]
struct Derived {
    analysis: Option<Arc<Analysis>>,
    nullclines: [Vec<Polyline>; 2],
    equilibria: Vec<Classified>,
}

impl Derived {
    fn refresh(&mut self, an: &Arc<Analysis>) {
        if self.analysis.as_ref().is_some_and(|a| Arc::ptr_eq(a, an)) {
            return;
        }
        let sys = &an.system;
        let slice = &an.slice;
        let equilibria = an
            .equilibria
            .iter()
            .map(|(p, _)| {
                let mut x = slice.base.clone();
                x[slice.ax] = p[0];
                x[slice.ay] = p[1];
                (*p, linearize(sys, &x, (slice.ax, slice.ay)))
            })
            .collect();
        *self = Self {
            analysis: Some(Arc::clone(an)),
            nullclines: an.nullclines.clone(),
            equilibria,
        };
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
    pub fn ui(&mut self, ui: &mut egui::Ui, model: &Model) -> Option<Vec<f64>> {
        self.show(ui, model, false)
    }

    /// Draws the portrait as a figure (no controls, the bounds on screen).
    pub fn figure(&mut self, ui: &mut egui::Ui, model: &Model) {
        let _ = self.show(ui, model, true);
    }

    fn show(&mut self, ui: &mut egui::Ui, model: &Model, figure: bool) -> Option<Vec<f64>> {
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
                ui.checkbox(&mut self.closed_loop, "closed loop")
                    .on_hover_text("draw the closed-loop field F± (else the open loop f)");
                ui.checkbox(&mut self.nullclines, "nullclines")
                    .on_hover_text(
                        "draw where x' = 0 and y' = 0 (not where a component only jumps across Σ)",
                    );
                self.plot.controls_ui(ui, home);
            });
            self.settings_ui(ui);
        }
        // Streamlines and separatrices are computed once per analysis, a frame's budget
        // at a time on screen, whole for a figure.
        self.derived.refresh(&an);
        let deadline = (!figure).then(|| web_time::Instant::now() + FRAME_BUDGET);
        let mut pending = false;
        if self.separatrices {
            pending |= !self
                .manifolds
                .advance(&an, &self.derived.equilibria, deadline);
        }
        if self.streamlines {
            pending |= !self.streams.advance(&an, self.closed_loop, deadline);
        }
        if pending {
            ui.ctx().request_repaint();
        }
        let (origins, tips) = self
            .arrow_cache
            .get(&an, self.closed_loop, self.arrows, self.arrow_length)
            .clone();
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
        let selected_k = model
            .pairs
            .list
            .iter()
            .position(|p| Some(p.id) == model.pairs.selected);
        let tube = disturbance_tube(model, &sys, ax, ay);
        let area = ui.max_rect();
        // The lines under the plot: why the selected pair stopped (wrapped), and the hover
        // readout; the plot leaves them their room.
        let selected = model
            .pair()
            .filter(|p| Arc::ptr_eq(&p.system, &sys))
            .map(|pr| crate::ui::plain(&settings::selected_text(pr)));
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
        let span = [estimate.width().max(1e-300), estimate.height().max(1e-300)];
        let eqs = &self.derived.equilibria;
        let axis_names = [names[ax].as_str(), names[ay].as_str()];
        let hover_eq = |pos: &egui_plot::HoverPosition<'_>| match pos {
            egui_plot::HoverPosition::NearDataPoint {
                plot_name, index, ..
            } if *plot_name == equilibria::ITEM => eqs
                .get(*index)
                .map(|(p, lin)| equilibria::equilibrium_text(*p, lin, axis_names)),
            _ => None,
        };
        let (streams, manifolds) = (&self.streams, &self.manifolds);
        let (show_streams, show_manifolds) = (self.streamlines, self.separatrices);
        let drawn_nullclines = &self.derived.nullclines;
        let resp = axes
            .apply(Plot::new("phase"), room)
            .height(plot_height)
            .legend(Legend::default().position(egui_plot::Corner::RightTop))
            .cursor_color(CROSSHAIR)
            .label_formatter(hover_eq)
            .show(ui, |pui| {
                if let Some(b) = set {
                    pui.set_plot_bounds(b);
                }
                if !origins.is_empty() {
                    pui.arrows(
                        Arrows::new("vector field", origins, tips).color(Color32::from_gray(150)),
                    );
                }
                if show_streams {
                    field::draw_streamlines(pui, &streams.lines);
                }
                if show_null {
                    draw_nullclines(pui, drawn_nullclines, names, ax, ay);
                }
                draw_sigma(pui, &an);
                if show_manifolds {
                    equilibria::draw_separatrices(pui, manifolds.branches.iter());
                }
                equilibria::draw_equilibria(pui, eqs, ink, span);
                if let Some((path, balls)) = &tube {
                    draw_tube(pui, path, balls);
                }
                for (k, pr) in &pairs {
                    let (cx, cy) = crate::ui::colormap::colours(*k);
                    // The selected pair is named in the legend; the others share one entry,
                    // so the legend stays two lines however many pairs there are.
                    let [nx, ny] = if Some(*k) == selected_k {
                        settings::pair_names(*k, pr.direction())
                    } else {
                        [OTHER_PAIRS.to_string(), OTHER_PAIRS.to_string()]
                    };
                    trajectory_lines(pui, &pr.x, ax, ay, &nx, cx, ink);
                    trajectory_lines(pui, &pr.y, ax, ay, &ny, cy, ink);
                    // The backward halves: the same names and colours, one curve through
                    // each start.
                    if let Some([bx, by]) = &pr.reverse {
                        trajectory_lines(pui, bx, ax, ay, &nx, cx, ink);
                        trajectory_lines(pui, by, ax, ay, &ny, cy, ink);
                    }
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
            let scale = [b.width().max(1e-300), b.height().max(1e-300)];
            let traj = pairs.iter().flat_map(|(k, pr)| {
                let [nx, ny] = settings::pair_names(*k, pr.direction());
                let mut v = vec![(nx.clone(), &pr.x), (ny.clone(), &pr.y)];
                if let Some([bx, by]) = &pr.reverse {
                    v.extend([(nx, bx), (ny, by)]);
                }
                v
            });
            let text = equilibria::nearest_equilibrium(&self.derived.equilibria, [p.x, p.y], scale)
                .map(|(q, lin)| equilibria::equilibrium_text(*q, lin, axis_names))
                .or_else(|| {
                    nearest_sample(traj, (ax, ay), [p.x, p.y], scale)
                        .map(|(name, i, tr)| sample_readout(&name, tr, i, names, (ax, ay)))
                });
            if let Some(text) = text {
                let r =
                    ui.add(egui::Label::new(egui::RichText::new(text).monospace().small()).wrap());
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

    /// The nullclines drawn for the analysis last shown: the analysis's lines without the
    /// "zeros" a jump across Σ makes.
    pub fn drawn_nullclines(&self) -> &[Vec<Polyline>; 2] {
        &self.derived.nullclines
    }

    /// How many direction-field arrows the last frame drew.
    pub fn arrow_count(&self) -> usize {
        self.arrow_cache.arrows.0.len()
    }

    /// The equilibria of the analysis last shown with their linearisation.
    pub fn classified_equilibria(&self) -> &[Classified] {
        &self.derived.equilibria
    }

    /// The separatrices computed for the analysis last shown (when they are drawn).
    pub fn separatrix_branches(&self) -> &[crate::jobs::separatrices::Separatrix] {
        &self.manifolds.branches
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

/// A path in the plotted plane.
pub type Polyline = Vec<[f64; 2]>;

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
    nullclines: &[Vec<Polyline>; 2],
    names: &[String],
    ax: usize,
    ay: usize,
) {
    for (c, lines) in nullclines.iter().enumerate() {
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

/// An analysis computed whole, for the tests of the portrait's parts.
#[cfg(test)]
pub(crate) mod testing {
    use std::sync::Arc;

    use crate::core::analysis::Slice;
    use crate::core::model::system::System;
    use crate::jobs::Resumable;
    use crate::jobs::analysis::{Analysis, AnalysisJob};

    /// The analysis of `sys` over its own slice at n × n.
    pub fn analysed(sys: &Arc<System>, n: usize) -> Arc<Analysis> {
        let mut job = AnalysisJob::new(Arc::clone(sys), Slice::from_system(sys), n, n);
        while !job.advance(f64::INFINITY) {}
        Arc::new(job.finish())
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
