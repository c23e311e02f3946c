//! The μ heatmap: μ(∂f/∂x) (or the closed loop μ(∂F±/∂x)) over the window, coloured around
//! the threshold −c_bar (S+ red, S- blue), Σ as a curve, C_d outlined, undefined points
//! magenta, a colour bar with −c_bar marked; a constant map says so.

mod colour;
mod colour_bar;
mod overlay;
mod readout;

pub use colour::two_colour_label;
pub use overlay::{
    CERTIFIED, COUNTEREXAMPLE, FAILS, Hatch, Pattern, UNDECIDED, boxes_image, hatched,
    verdict_legend,
};

use std::sync::Arc;

use egui_plot::{
    ColorConflictHandling, Legend, Line, LineStyle, Plot, PlotBounds, PlotImage, PlotPoint, Points,
};

use crate::core::analysis::{PointReport, Slice};
use crate::core::model::system::System;
use crate::jobs::analysis::Analysis;
use crate::jobs::projection::Worst;
use crate::ui::Model;
use crate::ui::plotctl::{Axes, PlotState, ranges, rectangle};
use colour_bar::{BAR_WIDTH, colour_bar_ui};
use overlay::{BREAKS, Layers, PROVED_HIDDEN, swatch};

/// How the map is coloured.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
pub enum ColourRange {
    /// The diverging map's range spans μ over C_d (the same colours while panning).
    OverCd,
    /// A range the user fixed: μ + c̄ in [−s, s].
    Locked(f64),
}

/// Heatmap settings (persisted) and caches (not).
#[derive(serde::Deserialize, serde::Serialize)]
#[serde(default)]
pub struct HeatmapView {
    /// Show μ of the closed loop (F+ on S+, F- on S-) instead of the open loop.
    pub closed_loop: bool,
    /// Draw Σ.
    pub show_sigma: bool,
    /// Outline C_d.
    pub show_cd: bool,
    /// Draw the certificate's boxes.
    pub show_boxes: bool,
    /// Two colours only: S+ (μ above −c̄) red, S- blue.
    pub two_colour: bool,
    /// The colour range.
    pub range: ColourRange,
    /// For n > 2: at each point the worst over the hidden states in C_d (sampled, with the
    /// interval guard), instead of the slice at their fixed values.
    pub worst_hidden: bool,
    #[serde(skip)]
    worst_texture: Option<([egui::TextureHandle; 2], Identity<Worst>)>,
    #[serde(skip)]
    boxes_texture: Option<(egui::TextureHandle, u64)>,
    #[serde(skip)]
    texture: Option<(egui::TextureHandle, TextureKey)>,
    /// The diverging range over C_d, per (system, loop, slice).
    #[serde(skip)]
    cd_scale: Option<(ScaleKey, f64)>,
    #[serde(skip)]
    scale: f64,
    #[serde(skip)]
    jump: Option<Vec<f64>>,
    #[serde(skip)]
    marker: Option<[f64; 2]>,
    #[serde(skip)]
    plot: PlotState,
    /// μ's value when the map is constant over the window.
    #[serde(skip)]
    constant: Option<f64>,
    #[serde(skip)]
    hover: Option<PointReport>,
    /// Where the last map's plot was placed, for the preview to take the same place.
    #[serde(skip)]
    placed: Option<Placed>,
}

/// A plot's place: the view's area, the top of the plot's row and the plot's size.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Placed {
    area: egui::Rect,
    top: f32,
    size: egui::Vec2,
}

/// What the texture's colours depend on: the analysis or the worst over the hidden states
/// it shows, the loop, c̄, the scale and the two-colour switch.
type TextureKey = (Source, bool, u64, u64, bool);
/// What the C_d range depends on: system, loop, axes, the hidden states' values.
type ScaleKey = (Identity<System>, bool, usize, usize, Vec<u64>);

/// Which value in an `Arc` a cache was filled from, held weakly: while the cache holds it,
/// the allocation stays, so that no newer value can take its address. (A bare address could
/// be that of a newer analysis allocated where a freed one was, whose texture would then be
/// shown for another system.)
#[derive(Debug)]
struct Identity<T>(std::sync::Weak<T>);

impl<T> Identity<T> {
    fn of(value: &Arc<T>) -> Self {
        Self(Arc::downgrade(value))
    }
}

impl<T> PartialEq for Identity<T> {
    fn eq(&self, other: &Self) -> bool {
        self.0.ptr_eq(&other.0)
    }
}

/// The data a heatmap texture is coloured from.
#[derive(Debug, PartialEq)]
enum Source {
    /// The slice's maps.
    Maps(Identity<Analysis>),
    /// The worst over the hidden states.
    Worst(Identity<Worst>),
}

/// What the heatmap asks of the playground in a frame (both taken by the next poll).
#[derive(Debug, Default)]
pub struct HeatmapAction {
    /// The window on screen at screen resolution, after a pan or zoom.
    pub window: Option<(Slice, usize, usize)>,
    /// The window and resolution of the worst over the hidden states, while it is shown.
    pub projection: Option<(Slice, usize, usize)>,
}

impl Default for HeatmapView {
    fn default() -> Self {
        Self {
            closed_loop: false,
            show_sigma: true,
            show_cd: true,
            show_boxes: true,
            two_colour: false,
            range: ColourRange::OverCd,
            worst_hidden: false,
            worst_texture: None,
            boxes_texture: None,
            texture: None,
            cd_scale: None,
            scale: 1.0,
            jump: None,
            marker: None,
            plot: PlotState::default(),
            constant: None,
            hover: None,
            placed: None,
        }
    }
}

/// The subscript of a norm's μ.
fn mu_name(sys: &System) -> String {
    format!(
        "μ{}",
        match sys.norm.kind.as_str() {
            "1" => "₁",
            "2" => "₂",
            _ => "∞",
        }
    )
}

impl HeatmapView {
    /// Drops cached textures (the headless renderer draws each figure in a new context).
    pub fn forget_textures(&mut self) {
        self.texture = None;
        self.boxes_texture = None;
        self.worst_texture = None;
    }

    /// In the worst-over-hidden mode, asks for the projection of the window on screen and
    /// returns it once it is for this system and window (the slice is drawn meanwhile).
    fn worst(&self, model: &Model, an: &Analysis, wants: &mut HeatmapAction) -> Option<Arc<Worst>> {
        if !self.worst_hidden || an.system.n < 3 {
            return None;
        }
        let current = model
            .system
            .as_ref()
            .is_some_and(|s| Arc::ptr_eq(s, &an.system));
        if current {
            let (nx, ny) = (an.mu_open.nx, an.mu_open.ny);
            wants.projection = Some((an.slice.clone(), nx, ny));
        }
        model.projection_for(an)
    }

    /// Centres the view on a state (from the conditions panel) and marks it.
    pub fn jump_to(&mut self, x: Vec<f64>) {
        self.jump = Some(x);
    }

    /// The colour range in use: μ + c̄ in [−scale, scale].
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// Draws the heatmap with its controls and hover readout; returns what it asks for.
    pub fn ui(&mut self, ui: &mut egui::Ui, model: &Model) -> HeatmapAction {
        self.show(ui, model, false)
    }

    /// Draws the heatmap as a figure: no controls, no readout, the bounds on screen.
    pub fn figure(&mut self, ui: &mut egui::Ui, model: &Model) -> HeatmapAction {
        self.show(ui, model, true)
    }

    fn show(&mut self, ui: &mut egui::Ui, model: &Model, figure: bool) -> HeatmapAction {
        let mut wants = HeatmapAction::default();
        if let Some(p) = model.edit.preview.as_ref().filter(|_| !figure) {
            self.preview_ui(ui, p);
            return wants;
        }
        let Some(an) = model.analysis.clone() else {
            crate::ui::working(ui);
            ui.label("computing the first map…");
            return wants;
        };
        // Everything drawn comes from the system the analysis was computed for (a newer
        // system is shown once its analysis arrives).
        let sys = Arc::clone(&an.system);
        if !figure {
            crate::ui::stale_marker(ui, model, &sys);
        }
        let (rx, ry) = (
            sys.scenario.range(an.slice.ax),
            sys.scenario.range(an.slice.ay),
        );
        let home = PlotBounds::from_min_max([rx[0], ry[0]], [rx[1], ry[1]]);
        self.title_ui(ui, &sys, model, home, figure);
        if let Some(v) = self.constant {
            ui.label(format!(
                "the map is constant: μ = {} over the whole window",
                crate::ui::number(v)
            ));
        }
        let worst = self.worst(model, &an, &mut wants);
        if self.worst_hidden && sys.n > 2 && worst.is_none() && !figure {
            ui.horizontal(|ui| {
                crate::ui::working(ui);
                ui.label("computing the worst over the hidden states… (the slice meanwhile)");
            });
        }
        self.colour(ui.ctx(), &an, worst.as_ref());
        let worst_tex = worst.as_ref().map(|w| self.worst_overlay(ui.ctx(), w));
        // The projection's own verdicts replace the certificate's boxes (both are the worst
        // over the hidden states; one at a time reads).
        let overlay = if worst_tex.is_some() {
            None
        } else {
            self.overlay(ui.ctx(), model, &sys, an.slice.ax, an.slice.ay)
        };
        let Some((tex, _)) = &self.texture else {
            return wants;
        };
        let tex_id = tex.id();
        let hover_h = if figure { 0.0 } else { 22.0 };
        let avail = ui.available_size();
        let mut set = self.plot.bounds(&an, home, figure);
        if let Some(j) = self.jump.take() {
            let (ax, ay) = (an.slice.ax, an.slice.ay);
            self.marker = Some([j[ax], j[ay]]);
            let b = self.plot.last().unwrap_or(home);
            let (w, h) = (b.width(), b.height());
            set = Some(PlotBounds::from_min_max(
                [j[ax] - w / 2.0, j[ay] - h / 2.0],
                [j[ax] + w / 2.0, j[ay] + h / 2.0],
            ));
        }
        let mut drawn = None;
        if !figure {
            self.placed = Some(Placed {
                area: ui.max_rect(),
                top: ui.cursor().top(),
                size: plot_size(avail, hover_h),
            });
        }
        ui.horizontal(|ui| {
            let plot_size = plot_size(avail, hover_h);
            let layers = Layers {
                map: tex_id,
                certificate: overlay,
                worst: worst_tex,
            };
            drawn = Some(self.plot_ui(ui, model, &an, layers, set, plot_size));
            colour_bar_ui(
                ui,
                self.scale,
                sys.c_bar(),
                self.two_colour,
                BAR_WIDTH,
                plot_size.y,
            );
        });
        let Some((hovered, bounds, px)) = drawn else {
            return wants;
        };
        if figure {
            return wants;
        }
        self.plot.shown(bounds);
        wants.window = want_window(model, &an, bounds, px);
        self.hover_ui(ui, &an, worst.as_deref(), hovered);
        wants
    }

    /// The host GPU's map of an edit that waits to be adopted: the image alone over the last
    /// bounds (the adopted system's Σ, boxes and readout would not be this system's), until
    /// the edit's own analysis replaces it.
    fn preview_ui(&self, ui: &mut egui::Ui, p: &crate::ui::Preview) {
        let sys = &p.system;
        let (ax, ay) = (p.slice.ax, p.slice.ay);
        let what = if p.closed {
            format!("{}(∂F±/∂x), closed loop", mu_name(sys))
        } else {
            format!("{}(∂f/∂x), open loop", mu_name(sys))
        };
        let line = format!(
            "preview of the edit on the GPU: {what}, blue below −c_bar = {}; the analysis follows when you pause or let go",
            crate::ui::number(-sys.c_bar())
        );
        ui.add(egui::Label::new(egui::RichText::new(line).strong()).truncate())
            .on_hover_text(format!("drawn by {} in f32", p.gpu));
        let home =
            PlotBounds::from_min_max([p.slice.x[0], p.slice.y[0]], [p.slice.x[1], p.slice.y[1]]);
        let bounds = self.plot.last().unwrap_or(home);
        // In the last map's place (same area, its plot's top and size), so that the map does
        // not move or change scale while a slider is dragged.
        let plot_size = match self.placed {
            Some(placed) if placed.area == ui.max_rect() && ui.cursor().top() <= placed.top => {
                ui.add_space(placed.top - ui.cursor().top());
                placed.size
            }
            _ => plot_size(ui.available_size(), 22.0),
        };
        let names = &sys.scenario.states;
        let axes = Axes::new(names[ax].clone(), names[ay].clone());
        let room = axes.room(ui, ranges(&bounds), plot_size);
        ui.horizontal(|ui| {
            let resp = axes
                .apply(Plot::new("heatmap"), room)
                .width(plot_size.x)
                .height(plot_size.y)
                .show_grid(false)
                .show(ui, |pui| {
                    pui.set_plot_bounds(bounds);
                    pui.image(window_image(
                        "μ map (GPU preview)",
                        p.texture,
                        p.slice.x,
                        p.slice.y,
                    ));
                });
            axes.paint(ui, "heatmap", &resp.transform, room);
            colour_bar_ui(ui, self.scale, sys.c_bar(), false, BAR_WIDTH, plot_size.y);
        });
    }

    /// The title (what the colours mean) and, interactively, the controls.
    fn title_ui(
        &mut self,
        ui: &mut egui::Ui,
        sys: &System,
        model: &Model,
        home: PlotBounds,
        figure: bool,
    ) {
        let mu = mu_name(sys);
        let what = if self.closed_loop {
            format!("{mu}(∂F±/∂x), closed loop")
        } else {
            format!("{mu}(∂f/∂x), open loop")
        };
        let what = if self.worst_hidden && sys.n > 2 {
            format!("worst over the hidden states in C_d of {what}")
        } else {
            what
        };
        // With a typed H the colours say where the measure contracts, S± are H's sides.
        let title = if sys.auto_switching() {
            format!(
                "{what}: blue below −c_bar = {} (S⁻), red above (S⁺)",
                crate::ui::number(-sys.c_bar())
            )
        } else {
            format!(
                "{what}: blue below −c_bar = {}, red above; S± are the sides of the typed H, Σ is H = 0",
                crate::ui::number(-sys.c_bar())
            )
        };
        if figure {
            ui.strong(title);
            return;
        }
        ui.strong(title);
        ui.horizontal_wrapped(|ui| {
            ui.checkbox(&mut self.closed_loop, "closed loop");
            if sys.n > 2 {
                ui.checkbox(&mut self.worst_hidden, "worst over hidden states")
                    .on_hover_text("Alt+W. At each point the worst μ over the other states' range in C_d (sampled; green cells proved for every hidden state by interval arithmetic, purple where a hidden state breaks condition 1 or 2)");
            }
            ui.checkbox(&mut self.show_sigma, "Σ");
            ui.checkbox(&mut self.show_cd, "C_d");
            if model.design.certificate.is_some() {
                ui.checkbox(&mut self.show_boxes, "certificate")
                    .on_hover_text("green: certified, amber: undecided, purple: a condition fails");
            }
            let (label, tip) = two_colour_label(self.closed_loop);
            ui.checkbox(&mut self.two_colour, label).on_hover_text(tip);
            let mut locked = matches!(self.range, ColourRange::Locked(_));
            if ui
                .checkbox(&mut locked, "lock colours")
                .on_hover_text("keep the colour range while the system or window changes (default: the range over C_d)")
                .changed()
            {
                self.range = if locked {
                    ColourRange::Locked(self.scale)
                } else {
                    ColourRange::OverCd
                };
            }
            if let ColourRange::Locked(s) = &mut self.range {
                ui.add(
                    egui::DragValue::new(s)
                        .speed(0.05)
                        .range(1e-9..=1e12)
                        .prefix("|μ + c_bar| ≤ "),
                );
            }
            self.plot.controls_ui(ui, home);
        });
    }

    /// The plot itself; returns the hovered point, the bounds drawn and the size in pixels.
    #[allow(clippy::too_many_arguments)]
    fn plot_ui(
        &self,
        ui: &mut egui::Ui,
        model: &Model,
        an: &Analysis,
        layers: Layers,
        set: Option<PlotBounds>,
        size: egui::Vec2,
    ) -> (Option<PlotPoint>, PlotBounds, egui::Vec2) {
        let sys = &an.system;
        let names = &sys.scenario.states;
        let (ax, ay) = (an.slice.ax, an.slice.ay);
        let slice = &an.slice;
        let Layers {
            map: tex_id,
            certificate: overlay,
            worst,
        } = layers;
        let ink = crate::ui::ink(ui.visuals());
        let largest = model
            .design
            .largest
            .as_ref()
            .and_then(|b| b.as_ref().ok())
            .filter(|b| b.region.len() == sys.n && overlay.is_none())
            .map(|b| rectangle(b.region[ax], b.region[ay]));
        let axes = Axes::new(names[ax].clone(), names[ay].clone());
        let estimate = set.or(self.plot.last()).unwrap_or_else(|| {
            PlotBounds::from_min_max([slice.x[0], slice.y[0]], [slice.x[1], slice.y[1]])
        });
        let room = axes.room(ui, ranges(&estimate), size);
        let resp = axes
            .apply(Plot::new("heatmap"), room)
            .width(size.x)
            .height(size.y)
            .legend(
                Legend::default()
                    .position(egui_plot::Corner::RightTop)
                    .color_conflict_handling(ColorConflictHandling::PickFirst),
            )
            .show_grid(false)
            .cursor_color(super::phase::CROSSHAIR)
            .show(ui, |pui| {
                if let Some(b) = set {
                    pui.set_plot_bounds(b);
                }
                pui.image(window_image("μ map", tex_id, slice.x, slice.y));
                if let Some(w) = &worst {
                    let (x, y) = w.window;
                    for (name, hatch, texture) in [
                        (BREAKS, FAILS, w.breaks),
                        (PROVED_HIDDEN, CERTIFIED, w.proved),
                    ] {
                        swatch(pui, name, hatch, [x[0], y[0]]);
                        pui.image(window_image(name, texture, x, y));
                    }
                }
                if let Some(rect) = overlay.as_ref().and_then(|o| o.largest.clone()).or(largest) {
                    pui.line(
                        Line::new("largest certified box", rect)
                            .color(egui::Color32::from_rgb(20, 60, 200))
                            .width(2.5)
                            .style(LineStyle::dashed_dense()),
                    );
                }
                if let Some(o) = &overlay {
                    for (name, hatch) in &o.verdicts {
                        swatch(pui, name, *hatch, [o.rx[0], o.ry[0]]);
                    }
                    // Unnamed: the swatches above are the legend (an image has no colour).
                    pui.image(window_image("", o.texture, o.rx, o.ry));
                    for r in &o.outlines {
                        pui.line(
                            Line::new("", r.clone())
                                .color(egui::Color32::from_rgba_unmultiplied(20, 20, 20, 110))
                                .width(1.0),
                        );
                    }
                    if let Some(p) = o.counterexample {
                        pui.points(
                            Points::new("counterexample", vec![p])
                                .radius(8.0)
                                .shape(egui_plot::MarkerShape::Cross)
                                .color(COUNTEREXAMPLE),
                        );
                    }
                }
                if self.show_sigma {
                    // The automatic H is μ + c̄; a typed H has its own zero set.
                    let name = if sys.auto_switching() {
                        "Σ (μ = −c_bar)"
                    } else {
                        "Σ (H = 0)"
                    };
                    for line in &an.sigma {
                        pui.line(Line::new(name, line.clone()).color(ink).width(2.5));
                    }
                }
                if self.show_cd {
                    let (rx, ry) = (sys.scenario.range(ax), sys.scenario.range(ay));
                    pui.line(
                        Line::new("C_d", rectangle(rx, ry))
                            .color(egui::Color32::from_rgb(0, 130, 60))
                            .width(2.0)
                            .style(LineStyle::dashed_loose()),
                    );
                }
                if let Some(m) = self.marker {
                    pui.points(
                        Points::new("worst point", vec![m])
                            .radius(6.0)
                            .shape(egui_plot::MarkerShape::Diamond)
                            .color(egui::Color32::from_rgb(255, 200, 0)),
                    );
                }
                pui.pointer_coordinate()
            });
        axes.paint(ui, "heatmap", &resp.transform, room);
        (
            // The readout is for the point under the pointer, not wherever the pointer is.
            resp.inner.filter(|_| resp.response.hovered()),
            *resp.transform.bounds(),
            resp.response.rect.size() * ui.ctx().pixels_per_point(),
        )
    }
}

/// The window to recompute at screen resolution when the window changed (pan/zoom) — only
/// for the system on screen, never a window of the previous one for a new system.
fn want_window(
    model: &Model,
    an: &Analysis,
    b: PlotBounds,
    px: egui::Vec2,
) -> Option<(Slice, usize, usize)> {
    let current = model
        .system
        .as_ref()
        .is_some_and(|s| Arc::ptr_eq(s, &an.system));
    let (bx, by) = ([b.min()[0], b.max()[0]], [b.min()[1], b.max()[1]]);
    if current && bx[1] > bx[0] && by[1] > by[0] {
        let nx = ((px.x as usize).clamp(64, 512) / 16) * 16;
        let ny = ((px.y as usize).clamp(64, 512) / 16) * 16;
        let want = Slice {
            x: bx,
            y: by,
            ..an.slice.clone()
        };
        Some((want, nx, ny))
    } else {
        None
    }
}

/// The plot's size in `avail`, beside the colour bar and above `below` points (the readout).
fn plot_size(avail: egui::Vec2, below: f32) -> egui::Vec2 {
    egui::vec2(
        (avail.x - BAR_WIDTH - 8.0).max(100.0),
        (avail.y - below).max(100.0),
    )
}

/// `texture` drawn over the window `x` × `y` of the plot.
fn window_image(name: &str, texture: egui::TextureId, x: [f64; 2], y: [f64; 2]) -> PlotImage {
    PlotImage::new(
        name,
        texture,
        PlotPoint::new(0.5 * (x[0] + x[1]), 0.5 * (y[0] + y[1])),
        egui::vec2((x[1] - x[0]) as f32, (y[1] - y[0]) as f32),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cache_key_never_matches_a_newer_value_at_a_freed_values_address() {
        let first = Arc::new([0u64; 64]);
        let held = Identity::of(&first);
        assert!(held == Identity::of(&Arc::clone(&first)), "the same value");
        let address = Arc::as_ptr(&first);
        drop(first);
        // Freed while the key holds it: its allocation stays, so a newer value of the same
        // size cannot be allocated where it was (with a bare address it often is).
        for _ in 0..64 {
            let newer = Arc::new([1u64; 64]);
            assert_ne!(Arc::as_ptr(&newer), address);
            assert!(held != Identity::of(&newer));
        }
    }
}
