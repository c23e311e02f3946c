//! Figures, not screenshots: a view drawn without its controls in a fresh egui context
//! ([`Figure::draw`]), then written as SVG from its shapes ([`Figure::to_svg`]) or as PNG by a
//! small software rasteriser of its tessellated meshes ([`Figure::to_png`], the app's export on
//! every platform). The headless renderer uploads the same [`Figure`] to wgpu instead, so the
//! app's export and `render` draw through the same view code.

use std::collections::HashMap;
use std::fmt::Write as _;

use egui::epaint::{self, ClippedShape, Color32, ImageDelta, Pos2, Shape, TextureId};

/// A drawn figure: egui's shapes, the textures they use and the context that laid them out.
pub struct Figure {
    /// The context the figure was drawn in (tessellation needs its fonts).
    pub ctx: egui::Context,
    /// What was painted, in paint order.
    pub shapes: Vec<ClippedShape>,
    /// Every texture update of the passes, in order (font atlas, heatmaps).
    pub deltas: Vec<(TextureId, ImageDelta)>,
    /// Size in points.
    pub size_pts: egui::Vec2,
    /// Pixels per point of the PNG.
    pub pixels_per_point: f32,
}

impl Figure {
    /// Draws `ui` for a few passes (fonts, layout and plot bounds settle) at `size_pts` in a
    /// fresh light-themed context and keeps the last pass's shapes.
    pub fn draw(
        size_pts: egui::Vec2,
        pixels_per_point: f32,
        mut ui: impl FnMut(&mut egui::Ui),
    ) -> Self {
        let ctx = egui::Context::default();
        super::text::install_fonts(&ctx);
        ctx.set_theme(egui::Theme::Light);
        ctx.set_pixels_per_point(pixels_per_point);
        let screen = egui::Rect::from_min_size(Pos2::ZERO, size_pts);
        let mut deltas = Vec::new();
        let mut shapes = Vec::new();
        for pass in 0..3 {
            let input = egui::RawInput {
                screen_rect: Some(screen),
                time: Some(pass as f64 * 0.1),
                ..Default::default()
            };
            let mut out = ctx.run_ui(input, &mut ui);
            // Texture ids are applied in id order within a pass (the font atlas first).
            let mut set: Vec<_> = out.textures_delta.set.drain().collect();
            set.sort_by_key(|(id, _)| *id);
            for (id, list) in set {
                deltas.extend(list.into_iter().map(|d| (id, d)));
            }
            shapes = out.shapes;
        }
        Self {
            ctx,
            shapes,
            deltas,
            size_pts,
            pixels_per_point,
        }
    }

    /// Size of the PNG in pixels.
    pub fn size_px(&self) -> [u32; 2] {
        [
            (self.size_pts.x * self.pixels_per_point).round() as u32,
            (self.size_pts.y * self.pixels_per_point).round() as u32,
        ]
    }

    /// The final content of every texture (deltas applied in order).
    pub fn textures(&self) -> HashMap<TextureId, egui::ColorImage> {
        let mut out: HashMap<TextureId, egui::ColorImage> = HashMap::new();
        for (id, delta) in &self.deltas {
            let epaint::ImageData::Color(img) = &delta.image;
            match delta.pos {
                None => {
                    out.insert(*id, (**img).clone());
                }
                Some([x0, y0]) => {
                    if let Some(t) = out.get_mut(id) {
                        for y in 0..img.size[1] {
                            for x in 0..img.size[0] {
                                let (tx, ty) = (x0 + x, y0 + y);
                                if tx < t.size[0] && ty < t.size[1] {
                                    t.pixels[ty * t.size[0] + tx] = img.pixels[y * img.size[0] + x];
                                }
                            }
                        }
                    }
                }
            }
        }
        out
    }

    /// The figure as RGBA8 pixels (sRGB), on white, blended as egui-wgpu does on an sRGB
    /// target: each fragment's colour (vertex × texel, gamma-encoded, premultiplied) is
    /// decoded to linear and blended there.
    pub fn rasterize(&self) -> (Vec<u8>, [u32; 2]) {
        let [w, h] = self.size_px();
        let textures = self.textures();
        let prims = self
            .ctx
            .tessellate(self.shapes.clone(), self.pixels_per_point);
        let mut canvas = Canvas::new(w as usize, h as usize);
        for p in &prims {
            if let epaint::Primitive::Mesh(mesh) = &p.primitive {
                canvas.mesh(
                    mesh,
                    p.clip_rect,
                    self.pixels_per_point,
                    textures.get(&mesh.texture_id),
                );
            }
        }
        (canvas.into_rgba(), [w, h])
    }

    /// The figure as PNG.
    pub fn to_png(&self) -> Result<Vec<u8>, String> {
        let (rgba, size) = self.rasterize();
        encode_png(&rgba, size)
    }

    /// The figure as SVG: shapes become SVG elements (text stays text, each glyph at its
    /// position), images are embedded PNGs, clip rectangles become clip paths.
    pub fn to_svg(&self) -> String {
        let textures = self.textures();
        let mut svg = Svg::new(self.size_pts, textures);
        for cs in &self.shapes {
            svg.clip(cs.clip_rect);
            svg.shape(&cs.shape);
        }
        svg.finish()
    }
}

/// Encodes RGBA8 pixels (row-major, `size = [w, h]`) as PNG.
pub fn encode_png(rgba: &[u8], size: [u32; 2]) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, size[0], size[1]);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(rgba).map_err(|e| e.to_string())?;
    }
    Ok(out)
}

/// A premultiplied RGBA canvas in linear light (0..1 floats).
struct Canvas {
    w: usize,
    h: usize,
    px: Vec<[f32; 4]>,
}

impl Canvas {
    fn new(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            px: vec![[1.0; 4]; w * h],
        }
    }

    /// Rasterises a mesh's triangles at pixel centres inside the clip rectangle.
    fn mesh(
        &mut self,
        mesh: &epaint::Mesh,
        clip: egui::Rect,
        ppp: f32,
        tex: Option<&egui::ColorImage>,
    ) {
        let cx0 = (clip.min.x * ppp).floor().max(0.0) as usize;
        let cy0 = (clip.min.y * ppp).floor().max(0.0) as usize;
        let cx1 = ((clip.max.x * ppp).ceil().max(0.0) as usize).min(self.w);
        let cy1 = ((clip.max.y * ppp).ceil().max(0.0) as usize).min(self.h);
        for tri in mesh.indices.chunks_exact(3) {
            let v = [
                &mesh.vertices[tri[0] as usize],
                &mesh.vertices[tri[1] as usize],
                &mesh.vertices[tri[2] as usize],
            ];
            let p = v.map(|v| [v.pos.x * ppp, v.pos.y * ppp]);
            let area = edge(p[0], p[1], p[2]);
            if area.abs() < 1e-12 {
                continue;
            }
            let (minx, maxx) = (
                p[0][0].min(p[1][0]).min(p[2][0]),
                p[0][0].max(p[1][0]).max(p[2][0]),
            );
            let (miny, maxy) = (
                p[0][1].min(p[1][1]).min(p[2][1]),
                p[0][1].max(p[1][1]).max(p[2][1]),
            );
            let x0 = (minx.floor().max(0.0) as usize).max(cx0);
            let y0 = (miny.floor().max(0.0) as usize).max(cy0);
            let x1 = ((maxx.ceil().max(0.0) as usize) + 1).min(cx1);
            let y1 = ((maxy.ceil().max(0.0) as usize) + 1).min(cy1);
            for y in y0..y1 {
                for x in x0..x1 {
                    let c = [x as f32 + 0.5, y as f32 + 0.5];
                    let b = [
                        edge(p[1], p[2], c) / area,
                        edge(p[2], p[0], c) / area,
                        edge(p[0], p[1], c) / area,
                    ];
                    if b.iter().any(|b| *b < -1e-6) {
                        continue;
                    }
                    let g = shade(&v, b, tex);
                    let src = [linear(g[0]), linear(g[1]), linear(g[2]), g[3]];
                    let d = &mut self.px[y * self.w + x];
                    for k in 0..4 {
                        d[k] = src[k] + d[k] * (1.0 - src[3]);
                    }
                }
            }
        }
    }

    fn into_rgba(self) -> Vec<u8> {
        self.px
            .iter()
            .flat_map(|p| {
                // The background is opaque: alpha stays 1, rgb needs no un-premultiplying.
                let g = |c: f32| (gamma(c).clamp(0.0, 1.0) * 255.0).round() as u8;
                [
                    g(p[0]),
                    g(p[1]),
                    g(p[2]),
                    (p[3].clamp(0.0, 1.0) * 255.0).round() as u8,
                ]
            })
            .collect()
    }
}

/// sRGB decoding (0..1).
fn linear(c: f32) -> f32 {
    if c < 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// sRGB encoding (0..1).
fn gamma(c: f32) -> f32 {
    if c < 0.0031308 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

fn edge(a: [f32; 2], b: [f32; 2], c: [f32; 2]) -> f32 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Vertex colour × texel (both premultiplied), interpolated at barycentric `b`.
fn shade(v: &[&epaint::Vertex; 3], b: [f32; 3], tex: Option<&egui::ColorImage>) -> [f32; 4] {
    let mut col = [0.0f32; 4];
    for (vk, bk) in v.iter().zip(b) {
        let c = vk.color.to_array();
        for k in 0..4 {
            col[k] += bk * c[k] as f32 / 255.0;
        }
    }
    if let Some(t) = tex {
        let u = b[0] * v[0].uv.x + b[1] * v[1].uv.x + b[2] * v[2].uv.x;
        let w = b[0] * v[0].uv.y + b[1] * v[1].uv.y + b[2] * v[2].uv.y;
        let tx = ((u * t.size[0] as f32) as usize).min(t.size[0].saturating_sub(1));
        let ty = ((w * t.size[1] as f32) as usize).min(t.size[1].saturating_sub(1));
        if let Some(texel) = t.pixels.get(ty * t.size[0] + tx) {
            let tc = texel.to_array();
            for k in 0..4 {
                col[k] *= tc[k] as f32 / 255.0;
            }
        }
    }
    col
}

/// An SVG document being written.
struct Svg {
    body: String,
    defs: String,
    clips: Vec<egui::Rect>,
    open_clip: Option<usize>,
    textures: HashMap<TextureId, egui::ColorImage>,
    images: HashMap<(TextureId, [u32; 4]), String>,
    size: egui::Vec2,
}

fn colour_attr(name: &str, c: Color32) -> String {
    if c.a() == 0 {
        return format!(" {name}=\"none\"");
    }
    let [r, g, b, a] = c.to_srgba_unmultiplied();
    if a == 255 {
        format!(" {name}=\"#{r:02x}{g:02x}{b:02x}\"")
    } else {
        format!(
            " {name}=\"#{r:02x}{g:02x}{b:02x}\" {name}-opacity=\"{}\"",
            num(a as f32 / 255.0)
        )
    }
}

/// A path stroke's colour (a per-point colour callback is drawn grey).
fn stroke_colour(stroke: &epaint::PathStroke) -> Color32 {
    match stroke.color {
        epaint::ColorMode::Solid(c) => c,
        epaint::ColorMode::UV(_) => Color32::GRAY,
    }
}

/// An SVG coordinate pair.
fn point(p: Pos2) -> String {
    format!("{},{}", num(p.x), num(p.y))
}

fn stroke_attrs(width: f32, c: Color32) -> String {
    if width <= 0.0 || c.a() == 0 {
        return " stroke=\"none\"".into();
    }
    format!(
        "{} stroke-width=\"{}\"",
        colour_attr("stroke", c),
        num(width)
    )
}

/// A coordinate with at most two decimals (1/100 point), trailing zeros dropped.
fn num(v: f32) -> String {
    let s = format!("{:.2}", v);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

impl Svg {
    fn new(size: egui::Vec2, textures: HashMap<TextureId, egui::ColorImage>) -> Self {
        Self {
            body: String::new(),
            defs: String::new(),
            clips: Vec::new(),
            open_clip: None,
            textures,
            images: HashMap::new(),
            size,
        }
    }

    /// Starts a group for a clip rectangle (consecutive shapes share one).
    fn clip(&mut self, rect: egui::Rect) {
        let k = match self.clips.iter().position(|r| *r == rect) {
            Some(k) => k,
            None => {
                self.clips.push(rect);
                let k = self.clips.len() - 1;
                let _ = write!(
                    self.defs,
                    "<clipPath id=\"c{k}\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath>",
                    num(rect.min.x),
                    num(rect.min.y),
                    num(rect.width().max(0.0)),
                    num(rect.height().max(0.0))
                );
                k
            }
        };
        if self.open_clip != Some(k) {
            if self.open_clip.is_some() {
                self.body.push_str("</g>\n");
            }
            let _ = writeln!(self.body, "<g clip-path=\"url(#c{k})\">");
            self.open_clip = Some(k);
        }
    }

    fn shape(&mut self, shape: &Shape) {
        match shape {
            Shape::Noop | Shape::Callback(_) => {}
            Shape::Vec(list) => list.iter().for_each(|s| self.shape(s)),
            Shape::Circle(c) => {
                let _ = writeln!(
                    self.body,
                    "<circle cx=\"{}\" cy=\"{}\" r=\"{}\"{}{}/>",
                    num(c.center.x),
                    num(c.center.y),
                    num(c.radius),
                    colour_attr("fill", c.fill),
                    stroke_attrs(c.stroke.width, c.stroke.color)
                );
            }
            Shape::Ellipse(e) => {
                let _ = writeln!(
                    self.body,
                    "<ellipse cx=\"{}\" cy=\"{}\" rx=\"{}\" ry=\"{}\"{}{}/>",
                    num(e.center.x),
                    num(e.center.y),
                    num(e.radius.x),
                    num(e.radius.y),
                    colour_attr("fill", e.fill),
                    stroke_attrs(e.stroke.width, e.stroke.color)
                );
            }
            Shape::LineSegment { points, stroke } => {
                let _ = writeln!(
                    self.body,
                    "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\"{}/>",
                    num(points[0].x),
                    num(points[0].y),
                    num(points[1].x),
                    num(points[1].y),
                    stroke_attrs(stroke.width, stroke.color)
                );
            }
            Shape::Path(p) => {
                let pts: Vec<String> = p
                    .points
                    .iter()
                    .map(|q| format!("{},{}", num(q.x), num(q.y)))
                    .collect();
                let colour = stroke_colour(&p.stroke);
                let tag = if p.closed { "polygon" } else { "polyline" };
                let _ = writeln!(
                    self.body,
                    "<{tag} points=\"{}\"{}{} stroke-linejoin=\"round\" stroke-linecap=\"round\"/>",
                    pts.join(" "),
                    colour_attr(
                        "fill",
                        if p.closed {
                            p.fill
                        } else {
                            Color32::TRANSPARENT
                        }
                    ),
                    stroke_attrs(p.stroke.width, colour)
                );
            }
            Shape::Rect(r) => self.rect(r),
            Shape::Text(t) => self.text(t),
            Shape::Mesh(m) => self.mesh(m),
            Shape::QuadraticBezier(b) => {
                let [p0, p1, p2] = b.points.map(point);
                self.path(&format!("M{p0} Q{p1} {p2}"), b.closed, b.fill, &b.stroke);
            }
            Shape::CubicBezier(b) => {
                let [p0, p1, p2, p3] = b.points.map(point);
                self.path(
                    &format!("M{p0} C{p1} {p2} {p3}"),
                    b.closed,
                    b.fill,
                    &b.stroke,
                );
            }
            // Bands and anything newer: drawn through their tessellation.
            other => {
                let mut mesh = epaint::Mesh::default();
                let mut tess = epaint::Tessellator::new(
                    1.0,
                    epaint::TessellationOptions::default(),
                    [1, 1],
                    Vec::new(),
                );
                tess.tessellate_shape(other.clone(), &mut mesh);
                self.mesh(&mesh);
            }
        }
    }

    /// An SVG path (a Bézier curve), filled only when closed.
    fn path(&mut self, d: &str, closed: bool, fill: Color32, stroke: &epaint::PathStroke) {
        let _ = writeln!(
            self.body,
            "<path d=\"{d}\"{}{}/>",
            colour_attr("fill", if closed { fill } else { Color32::TRANSPARENT }),
            stroke_attrs(stroke.width, stroke_colour(stroke))
        );
    }

    fn rect(&mut self, r: &epaint::RectShape) {
        let rect = r.rect;
        if let Some(brush) = &r.brush {
            self.image(brush.fill_texture_id, rect, brush.uv, r.fill);
        } else {
            let _ = writeln!(
                self.body,
                "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" rx=\"{}\"{}{}/>",
                num(rect.min.x),
                num(rect.min.y),
                num(rect.width().max(0.0)),
                num(rect.height().max(0.0)),
                num(r.corner_radius.nw as f32),
                colour_attr("fill", r.fill),
                stroke_attrs(r.stroke.width, r.stroke.color)
            );
        }
    }

    fn text(&mut self, t: &epaint::TextShape) {
        let angle = t.angle.to_degrees();
        let rotate = if angle.abs() > 1e-3 {
            format!(
                " transform=\"rotate({} {} {})\"",
                num(angle),
                num(t.pos.x),
                num(t.pos.y)
            )
        } else {
            String::new()
        };
        for placed in &t.galley.rows {
            let row = &placed.row;
            let glyphs: Vec<_> = row.glyphs.iter().filter(|g| !g.chr.is_control()).collect();
            let Some(first) = glyphs.first() else {
                continue;
            };
            let text: String = glyphs.iter().map(|g| g.chr).collect();
            if text.trim().is_empty() {
                continue;
            }
            // Galleys laid out without a colour carry egui's placeholder, which the painter
            // replaces by the shape's fallback colour.
            let colour = t.override_text_color.unwrap_or_else(|| {
                row.visuals
                    .mesh
                    .vertices
                    .get(first.first_vertex as usize)
                    .map(|v| v.color)
                    .filter(|c| *c != Color32::PLACEHOLDER)
                    .unwrap_or(t.fallback_color)
            });
            let size = t
                .galley
                .job
                .sections
                .first()
                .map_or(14.0, |s| s.format.font_id.size);
            let family = match t
                .galley
                .job
                .sections
                .first()
                .map(|s| &s.format.font_id.family)
            {
                Some(egui::FontFamily::Monospace) => "monospace",
                _ => "sans-serif",
            };
            let origin = t.pos + placed.pos.to_vec2();
            // The run keeps egui's width whatever font the viewer has.
            let last = glyphs.last().unwrap_or(first);
            let width = last.pos.x + last.advance_width - first.pos.x;
            let _ = writeln!(
                self.body,
                "<text x=\"{}\" y=\"{}\" textLength=\"{}\" lengthAdjust=\"spacingAndGlyphs\" font-family=\"{family}\" font-size=\"{}\"{}{rotate}>{}</text>",
                num(origin.x + first.pos.x),
                num(origin.y + first.pos.y),
                num(width),
                num(size),
                colour_attr("fill", colour.gamma_multiply(t.opacity_factor)),
                escape(&text)
            );
        }
    }

    /// A mesh: a textured quad becomes an embedded image; anything else, its triangles.
    fn mesh(&mut self, m: &epaint::Mesh) {
        if m.texture_id != TextureId::default() && m.vertices.len() == 4 && m.indices.len() == 6 {
            let (mut lo, mut hi) = (m.vertices[0].pos, m.vertices[0].pos);
            let (mut ulo, mut uhi) = (m.vertices[0].uv, m.vertices[0].uv);
            for v in &m.vertices {
                lo = lo.min(v.pos);
                hi = hi.max(v.pos);
                ulo = ulo.min(v.uv);
                uhi = uhi.max(v.uv);
            }
            let tint = m.vertices[0].color;
            self.image(
                m.texture_id,
                egui::Rect::from_min_max(lo, hi),
                egui::Rect::from_min_max(ulo, uhi),
                tint,
            );
            return;
        }
        for tri in m.indices.chunks_exact(3) {
            let p: Vec<String> = tri
                .iter()
                .map(|&i| {
                    let q = m.vertices[i as usize].pos;
                    format!("{},{}", num(q.x), num(q.y))
                })
                .collect();
            let c = m.vertices[tri[0] as usize].color;
            let _ = writeln!(
                self.body,
                "<polygon points=\"{}\"{}/>",
                p.join(" "),
                colour_attr("fill", c)
            );
        }
    }

    /// A texture region as an embedded PNG (each distinct region once, in `<defs>`).
    fn image(&mut self, id: TextureId, rect: egui::Rect, uv: egui::Rect, tint: Color32) {
        let Some(tex) = self.textures.get(&id) else {
            return;
        };
        let [tw, th] = tex.size;
        let px = |v: f32, n: usize| ((v * n as f32).round().max(0.0) as usize).min(n);
        let (x0, x1, y0, y1) = (
            px(uv.min.x, tw),
            px(uv.max.x, tw),
            px(uv.min.y, th),
            px(uv.max.y, th),
        );
        if x1 <= x0 || y1 <= y0 {
            return;
        }
        let key = (id, [x0 as u32, y0 as u32, x1 as u32, y1 as u32]);
        let href = match self.images.get(&key) {
            Some(h) => h.clone(),
            None => {
                let region = tex.region_by_pixels([x0, y0], [x1 - x0, y1 - y0]);
                let rgba: Vec<u8> = region
                    .pixels
                    .iter()
                    .flat_map(|c| c.to_srgba_unmultiplied())
                    .collect();
                let Ok(png) = encode_png(&rgba, [(x1 - x0) as u32, (y1 - y0) as u32]) else {
                    return;
                };
                let h = format!("data:image/png;base64,{}", base64(&png));
                self.images.insert(key, h.clone());
                h
            }
        };
        let opacity = if tint.a() < 255 {
            format!(" opacity=\"{}\"", num(tint.a() as f32 / 255.0))
        } else {
            String::new()
        };
        let _ = writeln!(
            self.body,
            "<image x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" preserveAspectRatio=\"none\" style=\"image-rendering:pixelated\"{opacity} href=\"{href}\"/>",
            num(rect.min.x),
            num(rect.min.y),
            num(rect.width()),
            num(rect.height())
        );
    }

    fn finish(mut self) -> String {
        if self.open_clip.is_some() {
            self.body.push_str("</g>\n");
        }
        format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">\n<defs>{}</defs>\n<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n{}</svg>\n",
            self.defs,
            self.body,
            w = num(self.size.x),
            h = num(self.size.y),
        )
    }
}

/// Standard base64 (for data URLs).
pub fn base64(bytes: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let v = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(T[(v >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_the_rfc_examples() {
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), coded);
        }
    }

    #[test]
    fn a_figure_rasterises_and_writes_svg_with_its_text() {
        let fig = Figure::draw(egui::vec2(200.0, 100.0), 1.0, |ui| {
            egui::CentralPanel::default().show(ui, |ui| {
                ui.label("hello figure");
                let (r, _) = ui.allocate_exact_size(egui::vec2(50.0, 20.0), egui::Sense::hover());
                ui.painter().rect_filled(r, 0.0, Color32::RED);
            });
        });
        let (rgba, [w, h]) = fig.rasterize();
        assert_eq!([w, h], [200, 100]);
        let red = rgba
            .chunks_exact(4)
            .filter(|p| p[0] > 240 && p[1] < 20 && p[2] < 20)
            .count();
        assert!(red > 800, "the red rectangle is drawn ({red} px)");
        let dark = rgba
            .chunks_exact(4)
            .filter(|p| p[0] < 120 && p[1] < 120)
            .count();
        assert!(dark > 20, "the text is drawn ({dark} px)");
        let svg = fig.to_svg();
        assert!(svg.starts_with("<svg"));
        assert!(svg.contains(">hello figure</text>"), "{svg}");
        assert!(svg.contains("fill=\"#ff0000\""));
    }
}
