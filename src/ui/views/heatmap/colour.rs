//! The map's colours: the plotted values μ + c̄ (of a grid or of the worst over the hidden
//! states), their rows in the diverging or the two-colour map, and the texture made of them.

use std::sync::Arc;

use crate::core::analysis::{Grid, Projection, Slice, h_map, mu_map};
use crate::core::model::system::Loop;
use crate::jobs::analysis::Analysis;
use crate::jobs::projection::Worst;
use crate::ui::colormap::{self, UNDEFINED, diverging};

use super::{ColourRange, HeatmapView, Identity, ScaleKey, Source};

/// The plotted values μ + c̄ of a grid (closed loop: F+ where H > 0, F- elsewhere).
pub(super) fn shifted_values(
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
pub(super) fn worst_values(p: &Projection, closed: bool, c: f64) -> Vec<f64> {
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
pub(super) fn finite_range((mut lo, mut hi): (f64, f64), row: &[f64]) -> (f64, f64) {
    for &v in row.iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo, hi)
}

/// A row of the map's colours, appended to `out`.
#[inline(never)]
pub(super) fn colour_row(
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
pub(super) fn two_colour(v: f64) -> egui::Color32 {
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

impl HeatmapView {
    /// (Re)colours the texture when the data, the loop, c̄ or the range changed.
    pub(super) fn colour(
        &mut self,
        ctx: &egui::Context,
        an: &Arc<Analysis>,
        worst: Option<&Arc<Worst>>,
    ) {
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
    pub(super) fn cd_scale(&mut self, an: &Analysis) -> f64 {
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
}
