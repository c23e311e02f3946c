//! The μ heatmap: μ(∂f/∂x) (or the closed loop μ(∂F±/∂x)) over the window, coloured around
//! the threshold −c_bar (S+ red, S- blue), Σ as a curve, C_d outlined, undefined points
//! magenta, a colour bar with −c_bar marked; a constant map says so.

use egui_plot::{
    ColorConflictHandling, Legend, Line, LineStyle, Plot, PlotBounds, PlotImage, PlotPoint, Points,
};

use std::sync::Arc;

use crate::core::analysis::{Grid, PointReport, Projection, Slice, h_map, measure_at, mu_map};
use crate::core::model::system::{Loop, System};
use crate::jobs::analysis::Analysis;
use crate::jobs::projection::Worst;
use crate::ui::Model;
use crate::ui::colormap::{self, UNDEFINED, diverging};
use crate::ui::plotctl::{Axes, PlotState, ranges, rectangle};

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

/// The plotted values μ + c̄ of a grid (closed loop: F+ where H > 0, F- elsewhere).
fn shifted_values(
    mu_open: &Grid,
    plus: &Grid,
    minus: &Grid,
    h: &Grid,
    closed: bool,
    c: f64,
) -> Vec<f64> {
    if closed {
        h.values
            .iter()
            .zip(plus.values.iter().zip(&minus.values))
            .map(|(h, (p, m))| {
                if !h.is_finite() {
                    f64::NAN
                } else if *h > 0.0 {
                    p + c
                } else {
                    m + c
                }
            })
            .collect()
    } else {
        mu_open.values.iter().map(|v| v + c).collect()
    }
}

/// The plotted values μ + c̄ of a projection: the worst over the hidden samples of the open
/// loop, or of the closed loop (F⁺ on S̄⁺, F⁻ on S̄⁻).
fn worst_values(p: &Projection, closed: bool, c: f64) -> Vec<f64> {
    if closed {
        (0..p.open.values.len()).map(|i| p.closed(i) + c).collect()
    } else {
        p.open.values.iter().map(|v| v + c).collect()
    }
}

/// The finite range `acc` widened by a row's values.
///
/// This and [`colour_row`] are called once per row on purpose: V8 runs a wasm function in
/// its baseline compiler until it has been called often enough to be optimised, so a loop
/// over a whole map inside one call stays several times slower in the browser.
#[inline(never)]
fn finite_range((mut lo, mut hi): (f64, f64), row: &[f64]) -> (f64, f64) {
    for &v in row.iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo, hi)
}

/// A row of the map's colours, appended to `out`.
#[inline(never)]
fn colour_row(
    row: &[f64],
    two: bool,
    table: &colormap::DivergingTable,
    out: &mut Vec<egui::Color32>,
) {
    if two {
        out.extend(row.iter().map(|&v| two_colour(v)));
    } else {
        out.extend(row.iter().map(|&v| table.colour(v)));
    }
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

    /// The projection's verdicts as two hatched images over the window it was computed
    /// for: purple where a hidden sample breaks condition 1 or 2 (a pixel per map point),
    /// green on the guard's cells that are proved for every hidden state (a pixel per cell,
    /// so the green is exactly the boxes proved).
    fn worst_overlay(&mut self, ctx: &egui::Context, w: &Arc<Worst>) -> WorstLayer {
        let key = Identity::of(w);
        let window = (w.projection.slice.x, w.projection.slice.y);
        if let Some((t, k)) = &self.worst_texture
            && *k == key
        {
            return WorstLayer {
                breaks: t[0].id(),
                proved: t[1].id(),
                window,
            };
        }
        let p = &w.projection;
        let (nx, ny) = (p.open.nx, p.open.ny);
        let breaks: Vec<u8> = (0..nx * ny)
            .map(|k| u8::from(p.breaks(k, w.system.c_bar()).contains(&true)))
            .collect();
        let cells = crate::jobs::projection::GUARD_CELLS;
        let proved: Vec<u8> = (0..cells * cells)
            .map(|k| u8::from(w.proved.get(k) == Some(&true)))
            .collect();
        let load = |name: &str, img: egui::ColorImage| {
            ctx.load_texture(name, img, egui::TextureOptions::NEAREST)
        };
        let px = [OVERLAY_PIXELS, OVERLAY_PIXELS];
        let t = [
            load("worst-breaks", hatched(&breaks, [nx, ny], px, &[FAILS])),
            load(
                "worst-proved",
                hatched(&proved, [cells, cells], px, &[CERTIFIED]),
            ),
        ];
        let layer = WorstLayer {
            breaks: t[0].id(),
            proved: t[1].id(),
            window,
        };
        self.worst_texture = Some((t, key));
        layer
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
    fn preview_ui(&mut self, ui: &mut egui::Ui, p: &crate::ui::Preview) {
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

    /// (Re)colours the texture when the data, the loop, c̄ or the range changed.
    fn colour(&mut self, ctx: &egui::Context, an: &Arc<Analysis>, worst: Option<&Arc<Worst>>) {
        let sys = &an.system;
        let c = sys.c_bar();
        let vals = match worst {
            Some(w) => worst_values(&w.projection, self.closed_loop, c),
            None => shifted_values(
                &an.mu_open,
                &an.mu_plus,
                &an.mu_minus,
                &an.h,
                self.closed_loop,
                c,
            ),
        };
        let scale = match (self.range, worst) {
            (ColourRange::Locked(s), _) => s,
            // The worst over C_d's hidden states has its own range.
            (ColourRange::OverCd, Some(_)) => colormap::scale_for(&vals),
            (ColourRange::OverCd, None) => self.cd_scale(an),
        };
        let key = (
            worst.map_or_else(
                || Source::Maps(Identity::of(an)),
                |w| Source::Worst(Identity::of(w)),
            ),
            self.closed_loop,
            c.to_bits(),
            scale.to_bits(),
            self.two_colour,
        );
        if self.texture.as_ref().is_some_and(|(_, k)| *k == key) {
            return;
        }
        self.scale = scale;
        let (nx, ny) = worst.map_or((an.mu_open.nx, an.mu_open.ny), |w| {
            (w.projection.open.nx, w.projection.open.ny)
        });
        let rows = || vals.chunks(nx.max(1));
        let (lo, hi) = rows().fold((f64::INFINITY, f64::NEG_INFINITY), finite_range);
        // A constant map would be one flat colour: say so instead of leaving a blank.
        self.constant = (lo == hi).then_some(lo - c);
        let mut pixels = Vec::with_capacity(nx * ny);
        // Texture rows go top to bottom; grid rows bottom (ymin) to top.
        let table = colormap::DivergingTable::new(scale);
        for row in rows().rev() {
            colour_row(row, self.two_colour, &table, &mut pixels);
        }
        let img = egui::ColorImage::new([nx, ny], pixels);
        match &mut self.texture {
            Some((t, k)) => {
                t.set(img, egui::TextureOptions::NEAREST);
                *k = key;
            }
            None => {
                self.texture = Some((
                    ctx.load_texture("mu-heatmap", img, egui::TextureOptions::NEAREST),
                    key,
                ))
            }
        }
    }

    /// The diverging range over C_d (a 64×64 map of the slice's plane over C_d), so that
    /// colours mean the same while panning.
    fn cd_scale(&mut self, an: &Analysis) -> f64 {
        let sys = &an.system;
        let key: ScaleKey = (
            Identity::of(sys),
            self.closed_loop,
            an.slice.ax,
            an.slice.ay,
            an.slice.base.iter().map(|v| v.to_bits()).collect(),
        );
        if let Some((k, s)) = &self.cd_scale
            && *k == key
        {
            return *s;
        }
        let cd = Slice {
            x: sys.scenario.range(an.slice.ax),
            y: sys.scenario.range(an.slice.ay),
            ..an.slice.clone()
        };
        let n = 64;
        let open = mu_map(sys, Loop::Open, &cd, n, n);
        let vals = if self.closed_loop {
            let plus = mu_map(sys, Loop::Plus, &cd, n, n);
            let minus = mu_map(sys, Loop::Minus, &cd, n, n);
            let h = h_map(sys, &cd, n, n);
            shifted_values(&open, &plus, &minus, &h, true, sys.c_bar())
        } else {
            shifted_values(&open, &open, &open, &open, false, sys.c_bar())
        };
        let s = colormap::scale_for(&vals);
        self.cd_scale = Some((key, s));
        s
    }

    /// The certificate's boxes over C_d (rasterised once per certificate), their outlines
    /// when few, and the counterexample.
    fn overlay(
        &mut self,
        ctx: &egui::Context,
        model: &Model,
        sys: &System,
        ax: usize,
        ay: usize,
    ) -> Option<Overlay> {
        let cert = model
            .design
            .certificate
            .as_ref()
            .filter(|_| self.show_boxes)?;
        let gen_ = model.design.generation;
        let region = sys.scenario.region_box();
        if self.boxes_texture.as_ref().is_none_or(|(_, g)| *g != gen_) {
            let img = boxes_image(cert, &region, ax, ay, OVERLAY_PIXELS);
            self.boxes_texture = Some((
                ctx.load_texture("certificate", img, egui::TextureOptions::NEAREST),
                gen_,
            ));
        }
        let outlines = if cert.boxes.len() <= 400 {
            cert.boxes
                .iter()
                .map(|b| rectangle([b.lo[ax], b.hi[ax]], [b.lo[ay], b.hi[ay]]))
                .collect()
        } else {
            Vec::new()
        };
        let largest = match &model.design.largest {
            Some(Ok(b)) if b.region.len() == sys.n => Some(rectangle(b.region[ax], b.region[ay])),
            _ => None,
        };
        self.boxes_texture.as_ref().map(|(t, _)| Overlay {
            verdicts: verdict_legend(cert),
            texture: t.id(),
            rx: region[ax],
            ry: region[ay],
            outlines,
            counterexample: cert.counterexample.as_ref().map(|c| [c.x[ax], c.x[ay]]),
            largest,
        })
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

    /// The readout under the plot: μ, H, the region and the active branch at the pointer.
    fn hover_ui(
        &mut self,
        ui: &mut egui::Ui,
        an: &Analysis,
        worst: Option<&Worst>,
        hovered: Option<PlotPoint>,
    ) {
        if let (Some(w), Some(p)) = (worst, hovered) {
            ui.label(egui::RichText::new(worst_readout(w, p)).monospace().small());
        }
        let sys = &an.system;
        let names = &sys.scenario.states;
        let (ax, ay) = (an.slice.ax, an.slice.ay);
        self.hover = hovered.map(|p| {
            let mut x = an.slice.base.clone();
            x[ax] = p.x;
            x[ay] = p.y;
            measure_at(sys, &x)
        });
        let text = match &self.hover {
            Some(r) => {
                let branch = match (r.branch, sys.norm.kind.as_str()) {
                    (Some(b), "1") => format!(", active column {}", b + 1),
                    (Some(b), "inf") => format!(", active row {}", b + 1),
                    (Some(_), _) => ", λmax branch".to_string(),
                    _ => String::new(),
                };
                let amb = if r.branch_ambiguous {
                    " (branches tie: ∇H one-sided)"
                } else {
                    ""
                };
                let n = crate::ui::number_short;
                format!(
                    "{} = {}, {} = {}: μ = {}, μ(F⁺) = {}, μ(F⁻) = {}, H = {} → {}{branch}{amb}",
                    names[ax],
                    n(r.point[ax]),
                    names[ay],
                    n(r.point[ay]),
                    n(r.mu_open_loop),
                    n(r.mu_plus),
                    n(r.mu_minus),
                    n(r.h),
                    crate::ui::text::region_symbol(r.region)
                )
            }
            None => "hover the map for μ, H, the region and the active branch".into(),
        };
        ui.label(egui::RichText::new(text).monospace().small());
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

/// The worst-over-hidden readout at a point: the worst μ of the open and the closed loop and
/// the hidden states where they are reached, which condition a hidden state breaks, and
/// whether the guard proved the point's cell.
fn worst_readout(w: &Worst, at: PlotPoint) -> String {
    let p = &w.projection;
    let sys = &w.system;
    let (nx, ny) = (p.open.nx, p.open.ny);
    let (tx, ty) = (
        (at.x - p.slice.x[0]) / (p.slice.x[1] - p.slice.x[0]),
        (at.y - p.slice.y[0]) / (p.slice.y[1] - p.slice.y[0]),
    );
    if !((0.0..=1.0).contains(&tx) && (0.0..=1.0).contains(&ty)) {
        return "outside the window of the worst-over-hidden map".into();
    }
    let index = |t: f64, n: usize| ((t * (n - 1) as f64).round() as usize).min(n - 1);
    let (ix, iy) = (index(tx, nx), index(ty, ny));
    let i = iy * nx + ix;
    let names = &sys.scenario.states;
    let hidden_at = |k: u32| {
        p.hidden
            .axes
            .iter()
            .zip(p.hidden.values(k as usize))
            .map(|(&a, v)| format!("{} = {v:.3}", names[a]))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let broken: Vec<&str> = p
        .breaks(i, sys.c_bar())
        .iter()
        .zip(["1", "2"])
        .filter_map(|(b, c)| b.then_some(c))
        .collect();
    // The cell under the pointer itself (not its nearest map point's).
    let cells = crate::jobs::projection::GUARD_CELLS;
    let cell = |t: f64| ((t * cells as f64).floor() as usize).min(cells - 1);
    let proved = w.proved.get(cell(ty) * cells + cell(tx)) == Some(&true);
    format!(
        "worst over {} hidden samples: μ = {} at {}; closed loop μ = {} at {}; {}{}",
        p.hidden.len(),
        crate::ui::number_short(p.open.values[i]),
        hidden_at(p.open_at[i]),
        crate::ui::number_short(p.closed(i)),
        hidden_at(p.closed_at[i]),
        if broken.is_empty() {
            "no sample breaks condition 1 or 2".to_string()
        } else {
            format!("a hidden state breaks condition {}", broken.join(" and "))
        },
        if proved {
            "; the pointer's cell is proved for every hidden state"
        } else {
            ""
        }
    )
}

/// The images of the plot: the map, the certificate's and the projection's verdicts.
struct Layers {
    map: egui::TextureId,
    certificate: Option<Overlay>,
    worst: Option<WorstLayer>,
}

/// The projection's two verdict images and the window they cover.
struct WorstLayer {
    breaks: egui::TextureId,
    proved: egui::TextureId,
    window: ([f64; 2], [f64; 2]),
}

/// The legend's names of the projection's two verdict layers.
const BREAKS: &str = "a hidden state breaks condition 1 or 2";
const PROVED_HIDDEN: &str = "proved for every hidden state";

/// A legend entry in `hatch`'s colour for the image drawn under `name` (an image's own
/// legend swatch has no colour): a line of one point at `at`, so it draws nothing on the
/// plot (the plot drops an empty series, legend entry and all).
fn swatch(pui: &mut egui_plot::PlotUi, name: &str, hatch: Hatch, at: [f64; 2]) {
    pui.line(Line::new(name, vec![at]).color(hatch.colour).width(3.0));
}

/// The legend entries of the verdicts a certificate has, in their overlay's colours.
pub fn verdict_legend(
    cert: &crate::core::verify::certify::Certificate,
) -> Vec<(&'static str, Hatch)> {
    use crate::core::verify::certify::Verdict;
    [
        (Verdict::Certified, "certified boxes", CERTIFIED),
        (Verdict::Undecided, "undecided boxes", UNDECIDED),
        (
            Verdict::Counterexample,
            "boxes where a condition fails",
            FAILS,
        ),
    ]
    .into_iter()
    .filter(|(v, _, _)| cert.boxes.iter().any(|b| b.verdict == *v))
    .map(|(_, name, hatch)| (name, hatch))
    .collect()
}

/// What the certificate adds to the map.
struct Overlay {
    /// The legend: each verdict present and its colour.
    verdicts: Vec<(&'static str, Hatch)>,
    texture: egui::TextureId,
    rx: [f64; 2],
    ry: [f64; 2],
    outlines: Vec<Vec<[f64; 2]>>,
    counterexample: Option<[f64; 2]>,
    largest: Option<Vec<[f64; 2]>>,
}

/// The counterexample marker: bright, so that it reads on the purple of failing boxes.
pub const COUNTEREXAMPLE: egui::Color32 = egui::Color32::from_rgb(255, 235, 0);

/// The two-colour checkbox's label and tooltip: what red and blue mean in the map shown.
/// On the open loop they are S⁺ and S⁻; on the closed loop, where F⁺ acts on S⁺ and F⁻ on
/// S⁻, they say whether the acting field contracts at c̄ (conditions 1 and 2), not the
/// region.
pub fn two_colour_label(closed_loop: bool) -> (&'static str, &'static str) {
    if closed_loop {
        (
            "sign only",
            "red where the acting field's μ > −c̄ (condition 1 or 2 fails), blue where μ < −c̄",
        )
    } else {
        (
            "S⁺ / S⁻ only",
            "S⁺ red (μ > −c̄), S⁻ blue (μ < −c̄), nothing in between",
        )
    }
}

/// S+ red, S- blue, Σ itself (exactly −c̄) white, undefined magenta.
fn two_colour(v: f64) -> egui::Color32 {
    if !v.is_finite() {
        UNDEFINED
    } else if v > 0.0 {
        diverging(1.0, 1.0)
    } else if v < 0.0 {
        diverging(-1.0, 1.0)
    } else {
        egui::Color32::WHITE
    }
}

/// The verdict overlays' images are this many pixels a side (hatch lines are pixels apart).
const OVERLAY_PIXELS: usize = 512;

/// How one verdict is drawn over the map: its region outlined in `colour` and hatched with
/// thin lines `period` pixels apart, so the μ map stays readable between them (a wash would
/// tint it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hatch {
    /// The outline's and the hatch lines' colour (also the legend swatch's).
    pub colour: egui::Color32,
    /// Pixels from one hatch line to the next.
    pub period: usize,
    /// The hatch lines' direction.
    pub pattern: Pattern,
}

/// The direction of a hatch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pattern {
    /// Lines rising to the right.
    Rising,
    /// Lines falling to the right.
    Falling,
    /// Both.
    Cross,
}

impl Hatch {
    fn on_line(&self, i: usize, row: usize, height: usize) -> bool {
        let rising = (i + row).is_multiple_of(self.period);
        let falling = (i + height - row).is_multiple_of(self.period);
        match self.pattern {
            Pattern::Rising => rising,
            Pattern::Falling => falling,
            Pattern::Cross => rising || falling,
        }
    }
}

/// Certified boxes and cells proved for every hidden state: green, sparse rising lines.
pub const CERTIFIED: Hatch = Hatch {
    colour: egui::Color32::from_rgb(0, 150, 60),
    period: 9,
    pattern: Pattern::Rising,
};
/// Undecided boxes: amber, falling lines.
pub const UNDECIDED: Hatch = Hatch {
    colour: egui::Color32::from_rgb(235, 150, 0),
    period: 7,
    pattern: Pattern::Falling,
};
/// Boxes and points where a condition fails: purple, cross-hatched.
pub const FAILS: Hatch = Hatch {
    colour: egui::Color32::from_rgb(110, 30, 190),
    period: 6,
    pattern: Pattern::Cross,
};

/// The alpha of outlines and hatch lines: nearly opaque, so the thin lines read on any μ.
const HATCH_ALPHA: u8 = 230;

/// `rank` (a `w` × `h` grid, row 0 at the bottom; 0 is nothing, k is `styles[k − 1]`) as an
/// image of `size` pixels: every region outlined on its border with a lower rank and hatched
/// inside, every other pixel transparent.
pub fn hatched(
    rank: &[u8],
    [w, h]: [usize; 2],
    [sx, sy]: [usize; 2],
    styles: &[Hatch],
) -> egui::ColorImage {
    // The source cell under an image pixel (image rows go top to bottom).
    let at = |i: usize, row: usize| {
        let c = (i * w / sx).min(w - 1);
        let r = ((sy - 1 - row) * h / sy).min(h - 1);
        rank[r * w + c]
    };
    let mut pixels = Vec::with_capacity(sx * sy);
    for row in 0..sy {
        for i in 0..sx {
            let r = at(i, row);
            let Some(style) = r.checked_sub(1).and_then(|k| styles.get(k as usize)) else {
                pixels.push(egui::Color32::TRANSPARENT);
                continue;
            };
            let lower = |di: isize, dr: isize| {
                let (ni, nr) = (i as isize + di, row as isize + dr);
                ni < 0
                    || nr < 0
                    || ni >= sx as isize
                    || nr >= sy as isize
                    || at(ni as usize, nr as usize) < r
            };
            let border = lower(-1, 0) || lower(1, 0) || lower(0, -1) || lower(0, 1);
            pixels.push(if border || style.on_line(i, row, sy) {
                let c = style.colour;
                egui::Color32::from_rgba_unmultiplied(c.r(), c.g(), c.b(), HATCH_ALPHA)
            } else {
                egui::Color32::TRANSPARENT
            });
        }
    }
    egui::ColorImage::new([sx, sy], pixels)
}

/// The certificate's leaves projected on the (ax, ay) plane of C_d: each pixel takes the
/// worst verdict of the boxes over it (counterexample, then undecided, then certified; so
/// for n > 2 it is the worst over the hidden states), outlined and hatched ([`hatched`]).
pub fn boxes_image(
    cert: &crate::core::verify::certify::Certificate,
    region: &[[f64; 2]],
    ax: usize,
    ay: usize,
    size: usize,
) -> egui::ColorImage {
    use crate::core::verify::certify::Verdict;
    let (rx, ry) = (region[ax], region[ay]);
    let (w, h) = ((rx[1] - rx[0]).max(1e-300), (ry[1] - ry[0]).max(1e-300));
    // Row 0 at the bottom of C_d.
    let mut rank = vec![0u8; size * size];
    for b in &cert.boxes {
        let r = match b.verdict {
            Verdict::Certified => 1,
            Verdict::Undecided => 2,
            Verdict::Counterexample => 3,
        };
        let px =
            |v: f64, lo: f64, span: f64| ((v - lo) / span * size as f64).clamp(0.0, size as f64);
        let (i0, i1) = (px(b.lo[ax], rx[0], w), px(b.hi[ax], rx[0], w));
        let (j0, j1) = (px(b.lo[ay], ry[0], h), px(b.hi[ay], ry[0], h));
        let (i0, mut i1) = (i0.floor() as usize, i1.ceil() as usize);
        let (j0, mut j1) = (j0.floor() as usize, j1.ceil() as usize);
        i1 = i1.max(i0 + 1).min(size);
        j1 = j1.max(j0 + 1).min(size);
        for j in j0.min(size - 1)..j1 {
            for i in i0.min(size - 1)..i1 {
                let p = &mut rank[j * size + i];
                *p = (*p).max(r);
            }
        }
    }
    hatched(
        &rank,
        [size, size],
        [size, size],
        &[CERTIFIED, UNDECIDED, FAILS],
    )
}

/// A vertical colour bar for v = μ + c_bar ∈ [−s, s] (labelled in μ) with the −c_bar level
/// (v = 0) marked; in two-colour mode, the two regions.
/// The colour bar's width beside the plot (points).
const BAR_WIDTH: f32 = 104.0;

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

fn colour_bar_ui(ui: &mut egui::Ui, scale: f64, c_bar: f64, two: bool, width: f32, height: f32) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(width, height), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    let text_color = ui.visuals().text_color();
    let font = egui::FontId::proportional(11.0);
    let text = |pos: egui::Pos2, s: String| {
        painter.text(pos, egui::Align2::LEFT_CENTER, s, font.clone(), text_color);
    };
    let bar = egui::Rect::from_min_max(
        rect.min + egui::vec2(4.0, 20.0),
        egui::pos2(rect.min.x + 20.0, rect.max.y - 36.0),
    );
    let steps = 64;
    for k in 0..steps {
        let t0 = k as f32 / steps as f32;
        let t1 = (k + 1) as f32 / steps as f32;
        let v = scale * (1.0 - 2.0 * (t0 as f64 + 0.5 / steps as f64));
        let r = egui::Rect::from_min_max(
            egui::pos2(bar.min.x, bar.min.y + t0 * bar.height()),
            egui::pos2(bar.max.x, bar.min.y + t1 * bar.height()),
        );
        painter.rect_filled(
            r,
            0.0,
            if two {
                two_colour(v)
            } else {
                diverging(v, scale)
            },
        );
    }
    painter.rect_stroke(
        bar,
        0.0,
        egui::Stroke::new(1.0, text_color),
        egui::StrokeKind::Outside,
    );
    let label = |v: f64| crate::ui::number_short(v - c_bar);
    text(
        egui::pos2(rect.min.x + 2.0, rect.min.y + 8.0),
        "μ  (red above)".into(),
    );
    if two {
        text(
            egui::pos2(bar.max.x + 3.0, bar.min.y + 0.25 * bar.height()),
            "S⁺".into(),
        );
        text(
            egui::pos2(bar.max.x + 3.0, bar.min.y + 0.75 * bar.height()),
            "S⁻".into(),
        );
    } else {
        text(egui::pos2(bar.max.x + 3.0, bar.min.y), label(scale));
        text(egui::pos2(bar.max.x + 3.0, bar.max.y), label(-scale));
    }
    let mid = bar.center().y;
    painter.line_segment(
        [
            egui::pos2(bar.min.x - 3.0, mid),
            egui::pos2(bar.max.x + 3.0, mid),
        ],
        egui::Stroke::new(2.0, text_color),
    );
    text(
        egui::pos2(bar.max.x + 3.0, mid),
        format!("−c_bar\n= {}", crate::ui::number_short(-c_bar)),
    );
    text(
        egui::pos2(rect.min.x + 2.0, bar.max.y + 12.0),
        "blue below".into(),
    );
    painter.rect_filled(
        egui::Rect::from_min_size(
            egui::pos2(rect.min.x + 4.0, bar.max.y + 22.0),
            egui::vec2(10.0, 10.0),
        ),
        0.0,
        UNDEFINED,
    );
    text(
        egui::pos2(rect.min.x + 17.0, bar.max.y + 27.0),
        "undefined".into(),
    );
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
