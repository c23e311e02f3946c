//! The μ heatmap: μ(∂f/∂x) (or the closed loop μ(∂F±/∂x)) over the window, coloured around
//! the threshold −c_bar (S+ red, S- blue), Σ as a curve, C_d outlined, undefined points
//! magenta, a colour bar with −c_bar marked; a constant map says so.

use egui_plot::{Legend, Line, LineStyle, Plot, PlotBounds, PlotImage, PlotPoint, Points};

use std::sync::Arc;

use super::Model;
use super::colormap::{self, UNDEFINED, diverging};
use crate::core::analysis::{PointReport, Slice, measure_at};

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
    #[serde(skip)]
    boxes_texture: Option<(egui::TextureHandle, u64)>,
    #[serde(skip)]
    texture: Option<(egui::TextureHandle, (usize, bool, u64))>,
    #[serde(skip)]
    scale: f64,
    #[serde(skip)]
    jump: Option<Vec<f64>>,
    #[serde(skip)]
    marker: Option<[f64; 2]>,
    #[serde(skip)]
    bounds_set: bool,
    /// The plotted axes of the last frame: new axes reset the plot bounds.
    #[serde(skip)]
    drawn_axes: Option<super::compute::PlotFrame>,
    /// μ's value when the map is constant over the window.
    #[serde(skip)]
    constant: Option<f64>,
    #[serde(skip)]
    hover: Option<PointReport>,
}

impl Default for HeatmapView {
    fn default() -> Self {
        Self {
            closed_loop: false,
            show_sigma: true,
            show_cd: true,
            show_boxes: true,
            boxes_texture: None,
            texture: None,
            scale: 1.0,
            jump: None,
            marker: None,
            bounds_set: false,
            drawn_axes: None,
            constant: None,
            hover: None,
        }
    }
}

impl HeatmapView {
    /// Drops cached textures (the headless renderer draws each figure in a new context).
    pub fn forget_textures(&mut self) {
        self.texture = None;
        self.boxes_texture = None;
    }

    /// Centres the view on a state (from the conditions panel) and marks it.
    pub fn jump_to(&mut self, x: Vec<f64>) {
        self.jump = Some(x);
    }

    /// Draws the heatmap.
    pub fn ui(&mut self, ui: &mut egui::Ui, model: &mut Model) {
        let Some(an) = model.analysis.clone() else {
            ui.spinner();
            ui.label("computing the first map…");
            return;
        };
        // Everything drawn comes from the system the analysis was computed for (a newer
        // system is shown once its analysis arrives).
        let sys = Arc::clone(&an.system);
        let names = &sys.scenario.states;
        super::stale_marker(ui, model, &sys);
        if let Some(v) = self.constant {
            ui.label(format!(
                "the map is constant: μ = {v} over the whole window"
            ));
        }
        let (ax, ay) = (an.slice.ax, an.slice.ay);
        let mu_name = format!(
            "μ{}",
            match sys.norm.kind.as_str() {
                "1" => "₁",
                "2" => "₂",
                _ => "∞",
            }
        );
        ui.horizontal(|ui| {
            ui.strong(if self.closed_loop {
                format!(
                    "{mu_name}(∂F±/∂x), closed loop: blue below −c_bar = {}",
                    -sys.c_bar
                )
            } else {
                format!(
                    "{mu_name}(∂f/∂x), open loop: blue below −c_bar = {}",
                    -sys.c_bar
                )
            });
            ui.separator();
            ui.checkbox(&mut self.closed_loop, "closed loop");
            ui.checkbox(&mut self.show_sigma, "Σ");
            ui.checkbox(&mut self.show_cd, "C_d");
            if model.design.certificate.is_some() {
                ui.checkbox(&mut self.show_boxes, "certificate")
                    .on_hover_text("green: certified, amber: undecided, purple: a condition fails");
            }
            if ui.button("reset view").clicked() {
                self.bounds_set = false;
            }
        });
        // (Re)colour the texture when the data, the loop or c_bar changed: no recompute of μ.
        let key = (
            std::sync::Arc::as_ptr(&an) as usize,
            self.closed_loop,
            sys.c_bar.to_bits(),
        );
        if self.texture.as_ref().is_none_or(|(_, k)| *k != key) {
            let c = sys.c_bar;
            let vals: Vec<f64> = if self.closed_loop {
                an.h.values
                    .iter()
                    .zip(an.mu_plus.values.iter().zip(&an.mu_minus.values))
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
                an.mu_open.values.iter().map(|v| v + c).collect()
            };
            self.scale = colormap::scale_for(&vals);
            let finite = vals.iter().copied().filter(|v| v.is_finite());
            let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
            // A constant map would be one flat colour: say so instead of leaving a blank.
            self.constant = (lo == hi).then_some(lo - c);
            let (nx, ny) = (an.mu_open.nx, an.mu_open.ny);
            let mut pixels = Vec::with_capacity(nx * ny);
            // Texture rows go top to bottom; grid rows bottom (ymin) to top.
            for iy in (0..ny).rev() {
                for ix in 0..nx {
                    pixels.push(diverging(vals[iy * nx + ix], self.scale));
                }
            }
            let img = egui::ColorImage::new([nx, ny], pixels);
            match &mut self.texture {
                Some((t, k)) => {
                    t.set(img, egui::TextureOptions::NEAREST);
                    *k = key;
                }
                None => {
                    self.texture = Some((
                        ui.ctx()
                            .load_texture("mu-heatmap", img, egui::TextureOptions::NEAREST),
                        key,
                    ))
                }
            }
        }
        // The certificate's leaves, rasterised once per certificate over C_d's window.
        let overlay = match (&model.design.certificate, self.show_boxes) {
            (Some(cert), true) => {
                let gen_ = model.design.generation;
                if self.boxes_texture.as_ref().is_none_or(|(_, g)| *g != gen_) {
                    let region = sys.scenario.region_box();
                    let img = boxes_image(cert, &region, ax, ay, 512);
                    self.boxes_texture = Some((
                        ui.ctx()
                            .load_texture("certificate", img, egui::TextureOptions::NEAREST),
                        gen_,
                    ));
                }
                let region = sys.scenario.region_box();
                let outlines: Vec<Vec<[f64; 2]>> = if cert.boxes.len() <= 400 {
                    cert.boxes
                        .iter()
                        .map(|b| {
                            let (x0, x1, y0, y1) = (b.lo[ax], b.hi[ax], b.lo[ay], b.hi[ay]);
                            vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]
                        })
                        .collect()
                } else {
                    Vec::new()
                };
                self.boxes_texture.as_ref().map(|(t, _)| {
                    (
                        t.id(),
                        region[ax],
                        region[ay],
                        outlines,
                        cert.counterexample.as_ref().map(|c| [c.x[ax], c.x[ay]]),
                    )
                })
            }
            _ => None,
        };
        let largest: Option<Vec<[f64; 2]>> = match &model.design.largest {
            Some(Ok(b)) if b.region.len() == sys.n => {
                let (x, y) = (b.region[ax], b.region[ay]);
                Some(vec![
                    [x[0], y[0]],
                    [x[1], y[0]],
                    [x[1], y[1]],
                    [x[0], y[1]],
                    [x[0], y[0]],
                ])
            }
            _ => None,
        };
        let Some((tex, _)) = &self.texture else {
            return;
        };
        let tex_id = tex.id();
        let slice = an.slice.clone();
        let cd = sys.scenario.clone();
        let jump = self.jump.take();
        if let Some(j) = &jump {
            self.marker = Some([j[ax], j[ay]]);
        }
        if super::compute::PlotFrame::of(&an).replaces(&mut self.drawn_axes) {
            self.bounds_set = false;
        }
        let reset = !self.bounds_set;
        self.bounds_set = true;
        let marker = self.marker;
        let sigma = an.sigma.clone();
        let (show_sigma, show_cd) = (self.show_sigma, self.show_cd);
        let bar_w = 96.0;
        let avail = ui.available_size();
        let hover_h = 22.0;
        let mut hovered = None;
        let mut bounds_px = None;
        ui.horizontal(|ui| {
            let plot = Plot::new("heatmap")
                .width((avail.x - bar_w - 8.0).max(100.0))
                .height((avail.y - hover_h).max(100.0))
                .x_axis_label(names[ax].clone())
                .y_axis_label(names[ay].clone())
                .legend(Legend::default().position(egui_plot::Corner::RightTop))
                .show_grid(false);
            let resp = plot.show(ui, |pui| {
                if reset {
                    let (rx, ry) = (cd.range(ax), cd.range(ay));
                    pui.set_plot_bounds(PlotBounds::from_min_max([rx[0], ry[0]], [rx[1], ry[1]]));
                }
                if let Some(j) = &jump {
                    let b = pui.plot_bounds();
                    let (w, h) = (b.width(), b.height());
                    pui.set_plot_bounds(PlotBounds::from_min_max(
                        [j[ax] - w / 2.0, j[ay] - h / 2.0],
                        [j[ax] + w / 2.0, j[ay] + h / 2.0],
                    ));
                }
                let centre = PlotPoint::new(
                    0.5 * (slice.x[0] + slice.x[1]),
                    0.5 * (slice.y[0] + slice.y[1]),
                );
                let size = egui::vec2(
                    (slice.x[1] - slice.x[0]) as f32,
                    (slice.y[1] - slice.y[0]) as f32,
                );
                pui.image(PlotImage::new(
                    format!("{mu_name} map"),
                    tex_id,
                    centre,
                    size,
                ));
                if let Some(rect) = &largest {
                    pui.line(
                        Line::new("largest certified box", rect.clone())
                            .color(egui::Color32::from_rgb(20, 60, 200))
                            .width(2.5)
                            .style(LineStyle::dashed_dense()),
                    );
                }
                if let Some((id, rx, ry, outlines, cx)) = &overlay {
                    let c = PlotPoint::new(0.5 * (rx[0] + rx[1]), 0.5 * (ry[0] + ry[1]));
                    let sz = egui::vec2((rx[1] - rx[0]) as f32, (ry[1] - ry[0]) as f32);
                    pui.image(PlotImage::new("certificate boxes", *id, c, sz));
                    for o in outlines {
                        pui.line(
                            Line::new("certificate boxes", o.clone())
                                .color(egui::Color32::from_rgba_unmultiplied(20, 20, 20, 160))
                                .width(1.0),
                        );
                    }
                    if let Some(p) = cx {
                        pui.points(
                            Points::new("counterexample", vec![*p])
                                .radius(7.0)
                                .shape(egui_plot::MarkerShape::Cross)
                                .color(egui::Color32::from_rgb(110, 30, 190)),
                        );
                    }
                }
                if show_sigma {
                    for line in &sigma {
                        pui.line(
                            Line::new("Σ (μ = −c_bar)", line.clone())
                                .color(egui::Color32::BLACK)
                                .width(2.5),
                        );
                    }
                }
                if show_cd {
                    let (rx, ry) = (cd.range(ax), cd.range(ay));
                    let rect = vec![
                        [rx[0], ry[0]],
                        [rx[1], ry[0]],
                        [rx[1], ry[1]],
                        [rx[0], ry[1]],
                        [rx[0], ry[0]],
                    ];
                    pui.line(
                        Line::new("C_d", rect)
                            .color(egui::Color32::from_rgb(0, 130, 60))
                            .width(2.0)
                            .style(LineStyle::dashed_loose()),
                    );
                }
                if let Some(m) = marker {
                    pui.points(
                        Points::new("worst point", vec![m])
                            .radius(6.0)
                            .shape(egui_plot::MarkerShape::Diamond)
                            .color(egui::Color32::from_rgb(255, 200, 0)),
                    );
                }
                pui.pointer_coordinate()
            });
            hovered = resp.inner;
            let b = resp.transform.bounds();
            bounds_px = Some((
                [b.min()[0], b.max()[0]],
                [b.min()[1], b.max()[1]],
                resp.response.rect.size() * ui.ctx().pixels_per_point(),
            ));
            colour_bar_ui(
                ui,
                self.scale,
                sys.c_bar,
                bar_w,
                (avail.y - hover_h).max(100.0),
            );
        });
        // Ask for a recompute at screen resolution when the window changed (pan/zoom) — only
        // for the system on screen, never a window of the previous one for a new system.
        let current = model.system.as_ref().is_some_and(|s| Arc::ptr_eq(s, &sys));
        if current
            && let Some((bx, by, px)) = bounds_px
            && bx[1] > bx[0]
            && by[1] > by[0]
        {
            let nx = ((px.x as usize).clamp(64, 512) / 16) * 16;
            let ny = ((px.y as usize).clamp(64, 512) / 16) * 16;
            let want = Slice {
                x: bx,
                y: by,
                ..slice.clone()
            };
            model.want_window = Some((want, nx, ny));
        }
        match hovered {
            Some(p) => {
                let mut x = slice.base.clone();
                x[ax] = p.x;
                x[ay] = p.y;
                self.hover = Some(measure_at(&sys, &x));
            }
            None => self.hover = None,
        }
        let text = match &self.hover {
            Some(r) => {
                let branch = match (r.branch, sys.norm.kind.as_str()) {
                    (Some(b), "1") => format!(", active column {}", b + 1),
                    (Some(b), "inf") => format!(", active row {}", b + 1),
                    (Some(_), _) => ", λmax branch".to_string(),
                    _ => String::new(),
                };
                let amb = if r.branch_ambiguous {
                    " (branches tie: grad H one-sided)"
                } else {
                    ""
                };
                format!(
                    "{} = {:.4}, {} = {:.4}: μ = {:.4}, μ(F+) = {:.4}, μ(F-) = {:.4}, H = {:.4} -> {}{branch}{amb}",
                    names[ax],
                    r.point[ax],
                    names[ay],
                    r.point[ay],
                    r.mu_open_loop,
                    r.mu_plus,
                    r.mu_minus,
                    r.h,
                    r.region.label()
                )
            }
            None => "hover the map for μ, H, the region and the active branch".into(),
        };
        ui.label(egui::RichText::new(text).monospace().small());
    }
}

/// The certificate's leaves projected on the (ax, ay) plane of C_d as a translucent image:
/// each pixel takes the worst verdict of the boxes over it (counterexample, then undecided,
/// then certified), so for n > 2 it is the worst over the hidden states.
pub fn boxes_image(
    cert: &crate::core::certify::Certificate,
    region: &[[f64; 2]],
    ax: usize,
    ay: usize,
    size: usize,
) -> egui::ColorImage {
    use crate::core::certify::Verdict;
    let (rx, ry) = (region[ax], region[ay]);
    let (w, h) = ((rx[1] - rx[0]).max(1e-300), (ry[1] - ry[0]).max(1e-300));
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
            // Image rows go top to bottom.
            let row = size - 1 - j;
            for i in i0.min(size - 1)..i1 {
                let p = &mut rank[row * size + i];
                *p = (*p).max(r);
            }
        }
    }
    let pixels = rank
        .into_iter()
        .map(|r| match r {
            1 => egui::Color32::from_rgba_unmultiplied(0, 170, 70, 90),
            2 => egui::Color32::from_rgba_unmultiplied(255, 180, 0, 200),
            3 => egui::Color32::from_rgba_unmultiplied(110, 30, 190, 200),
            _ => egui::Color32::TRANSPARENT,
        })
        .collect();
    egui::ColorImage::new([size, size], pixels)
}

/// A vertical colour bar for v = μ + c_bar ∈ [−s, s] with the −c_bar level (v = 0) marked.
fn colour_bar_ui(ui: &mut egui::Ui, scale: f64, c_bar: f64, width: f32, height: f32) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(width, height), egui::Sense::hover());
    let painter = ui.painter_at(rect);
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
        painter.rect_filled(r, 0.0, diverging(v, scale));
    }
    let text_color = ui.visuals().text_color();
    painter.rect_stroke(
        bar,
        0.0,
        egui::Stroke::new(1.0, text_color),
        egui::StrokeKind::Outside,
    );
    let font = egui::FontId::proportional(11.0);
    let label = |v: f64| format!("{:.3}", v - c_bar);
    painter.text(
        egui::pos2(bar.max.x + 3.0, bar.min.y),
        egui::Align2::LEFT_CENTER,
        label(scale),
        font.clone(),
        text_color,
    );
    painter.text(
        egui::pos2(bar.max.x + 3.0, bar.max.y),
        egui::Align2::LEFT_CENTER,
        label(-scale),
        font.clone(),
        text_color,
    );
    let mid = bar.center().y;
    painter.line_segment(
        [
            egui::pos2(bar.min.x - 3.0, mid),
            egui::pos2(bar.max.x + 3.0, mid),
        ],
        egui::Stroke::new(2.0, egui::Color32::BLACK),
    );
    painter.text(
        egui::pos2(bar.max.x + 3.0, mid),
        egui::Align2::LEFT_CENTER,
        format!("−c_bar\n= {:.2}", -c_bar),
        font.clone(),
        text_color,
    );
    painter.text(
        egui::pos2(rect.min.x + 2.0, rect.min.y + 8.0),
        egui::Align2::LEFT_CENTER,
        "μ  (S+ red)",
        font.clone(),
        text_color,
    );
    painter.text(
        egui::pos2(rect.min.x + 2.0, bar.max.y + 12.0),
        egui::Align2::LEFT_CENTER,
        "S- blue",
        font.clone(),
        text_color,
    );
    painter.rect_filled(
        egui::Rect::from_min_size(
            egui::pos2(rect.min.x + 4.0, bar.max.y + 22.0),
            egui::vec2(10.0, 10.0),
        ),
        0.0,
        UNDEFINED,
    );
    painter.text(
        egui::pos2(rect.min.x + 17.0, bar.max.y + 27.0),
        egui::Align2::LEFT_CENTER,
        "undefined",
        font,
        text_color,
    );
}
