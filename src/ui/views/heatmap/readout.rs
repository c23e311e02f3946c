//! The readout under the plot: μ, H, the region and the active branch at the pointer; over
//! the hidden states, their worst and where it breaks a condition.

use egui_plot::PlotPoint;

use crate::core::analysis::measure_at;
use crate::jobs::analysis::Analysis;
use crate::jobs::projection::Worst;

use super::HeatmapView;

/// The worst-over-hidden readout at a point: the worst μ of the open and the closed loop and
/// the hidden states where they are reached, which condition a hidden state breaks, and
/// whether the guard proved the point's cell.
pub(super) fn worst_readout(w: &Worst, at: PlotPoint) -> String {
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

impl HeatmapView {
    /// The readout under the plot: μ, H, the region and the active branch at the pointer.
    pub(super) fn hover_ui(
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
