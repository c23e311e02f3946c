//! The verdict layers over the map: the certificate's boxes and the projection's verdicts
//! as hatched images ([`Hatch`], [`hatched`], [`boxes_image`]), the counterexample's marker
//! and the legend swatches.

use std::sync::Arc;

use egui_plot::Line;

use crate::core::model::system::System;
use crate::jobs::projection::Worst;
use crate::ui::Model;
use crate::ui::plotctl::rectangle;

use super::{HeatmapView, Identity};

/// The images of the plot: the map, the certificate's and the projection's verdicts.
pub(super) struct Layers {
    pub(super) map: egui::TextureId,
    pub(super) certificate: Option<Overlay>,
    pub(super) worst: Option<WorstLayer>,
}

/// The projection's two verdict images and the window they cover.
pub(super) struct WorstLayer {
    pub(super) breaks: egui::TextureId,
    pub(super) proved: egui::TextureId,
    pub(super) window: ([f64; 2], [f64; 2]),
}

/// The legend's names of the projection's two verdict layers.
pub(super) const BREAKS: &str = "a hidden state breaks condition 1 or 2";

pub(super) const PROVED_HIDDEN: &str = "proved for every hidden state";

/// A legend entry in `hatch`'s colour for the image drawn under `name` (an image's own
/// legend swatch has no colour): a line of one point at `at`, so it draws nothing on the
/// plot (the plot drops an empty series, legend entry and all).
pub(super) fn swatch(pui: &mut egui_plot::PlotUi, name: &str, hatch: Hatch, at: [f64; 2]) {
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
pub(super) struct Overlay {
    /// The legend: each verdict present and its colour.
    pub(super) verdicts: Vec<(&'static str, Hatch)>,
    pub(super) texture: egui::TextureId,
    pub(super) rx: [f64; 2],
    pub(super) ry: [f64; 2],
    pub(super) outlines: Vec<Vec<[f64; 2]>>,
    pub(super) counterexample: Option<[f64; 2]>,
    pub(super) largest: Option<Vec<[f64; 2]>>,
}

/// The counterexample marker: bright, so that it reads on the purple of failing boxes.
pub const COUNTEREXAMPLE: egui::Color32 = egui::Color32::from_rgb(255, 235, 0);

/// The verdict overlays' images are this many pixels a side (hatch lines are pixels apart).
pub(super) const OVERLAY_PIXELS: usize = 512;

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
    pub(super) fn on_line(&self, i: usize, row: usize, height: usize) -> bool {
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
pub(super) const HATCH_ALPHA: u8 = 230;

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

impl HeatmapView {
    /// The projection's verdicts as two hatched images over the window it was computed
    /// for: purple where a hidden sample breaks condition 1 or 2 (a pixel per map point),
    /// green on the guard's cells that are proved for every hidden state (a pixel per cell,
    /// so the green is exactly the boxes proved).
    pub(super) fn worst_overlay(&mut self, ctx: &egui::Context, w: &Arc<Worst>) -> WorstLayer {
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

    /// The certificate's boxes over C_d (rasterised once per certificate), their outlines
    /// when few, and the counterexample.
    pub(super) fn overlay(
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
}
