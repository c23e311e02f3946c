//! The decay plot: log₁₀|x(t) − y(t)| against the bound K e^{−ct}|x₀ − y₀|, with the first
//! violation marked and the fitted rate printed; open loop beside the switched closed loop.

use crate::core::model::measure::NormKind;
use egui::Color32;
use egui_plot::{Legend, Line, LineStyle, Plot, VLine};

use crate::core::sim::{Bound, Distance};
use crate::ui::plotctl::{Axes, follow_bounds, nice_range, ranges};
use crate::ui::{Model, PairResult};

/// Decay-plot settings.
#[derive(Default, serde::Deserialize, serde::Serialize)]
#[serde(default)]
pub struct DecayView {
    /// Hide the open-loop curve.
    pub hide_open_loop: bool,
    /// Draw the other visible pairs' switched distances too (thin, in their colours).
    pub other_pairs: bool,
}

fn log_points(t: &[f64], v: &[f64]) -> Vec<[f64; 2]> {
    t.iter()
        .zip(v)
        .filter(|(_, v)| **v > 0.0 && v.is_finite())
        .map(|(t, v)| [*t, v.log10()])
        .collect()
}

impl DecayView {
    /// Draws the decay plot with its controls.
    pub fn ui(&mut self, ui: &mut egui::Ui, model: &Model) {
        self.show(ui, model, false);
    }

    /// Draws the decay plot as a figure.
    pub fn figure(&mut self, ui: &mut egui::Ui, model: &Model) {
        self.show(ui, model, true);
    }

    fn show(&mut self, ui: &mut egui::Ui, model: &Model, figure: bool) {
        let Some(pair) = model.pair() else {
            ui.label("launch a pair (click the phase portrait) to see |x − y| decay");
            return;
        };
        if !figure {
            crate::ui::stale_marker(ui, model, &pair.system);
        }
        let (dist, bound) = &pair.closed;
        let norm = format!(
            "|·|{}",
            match dist.norm {
                NormKind::One => "₁",
                NormKind::Two => "₂",
                NormKind::Inf => "∞",
            }
        );
        let title = format!(
            "{norm} distance of the pair {}, log scale",
            super::timeplot::pair_title(pair)
        );
        ui.horizontal_wrapped(|ui| {
            ui.strong(title);
            if !figure {
                ui.separator();
                ui.checkbox(&mut self.hide_open_loop, "hide open loop")
                    .on_hover_text("draw only the switched closed loop's distance");
                ui.checkbox(&mut self.other_pairs, "other pairs")
                    .on_hover_text("also the other visible pairs' switched distances, thin");
            }
        });
        ui.label(bound_caption(pair));
        let others = if self.other_pairs {
            other_pairs(model, pair)
        } else {
            Vec::new()
        };
        if !others.is_empty() {
            ui.label(format!(
                "thin: the switched distance of {} other visible pair{}",
                others.len(),
                if others.len() == 1 { "" } else { "s" }
            ));
        }
        let backward = pair.backward;
        let disturbed = disturbed_ui(ui, model, pair);
        let bound_pts = bound_points(dist, bound);
        let closed = log_points(&dist.t, &dist.value);
        let open = if self.hide_open_loop {
            None
        } else {
            pair.open
                .as_ref()
                .map(|(_, _, d)| log_points(&d.t, &d.value))
        };
        let violated = bound.violated_at;
        let home = {
            let mut series: Vec<&[[f64; 2]]> = vec![&closed];
            if let Some(o) = &open {
                series.push(o);
            }
            if !backward {
                series.push(&bound_pts);
            }
            series.extend(others.iter().map(|(_, p)| p.as_slice()));
            if let Some((d, tube)) = &disturbed {
                series.push(d);
                series.push(tube);
            }
            decay_bounds(&series, &dist.t)
        };
        let axes = Axes::new("t (s)", format!("log₁₀ {norm}")).log_y();
        let room = axes.room(ui, ranges(&home), ui.available_size());
        let resp = axes
            .apply(Plot::new("decay"), room)
            .legend(Legend::default().position(egui_plot::Corner::RightTop))
            .show(ui, |pui| {
                follow_bounds(pui, "decay", home, figure);
                pui.line(
                    Line::new("switched control", closed)
                        .color(Color32::from_rgb(20, 90, 200))
                        .width(2.5),
                );
                if let Some(o) = open {
                    pui.line(
                        Line::new("open loop", o)
                            .color(Color32::from_rgb(120, 120, 120))
                            .style(LineStyle::dotted_dense())
                            .width(2.0),
                    );
                }
                if !backward {
                    pui.line(
                        Line::new("K e^(−ct)|x₀−y₀|", bound_pts)
                            .color(Color32::from_rgb(200, 30, 30))
                            .style(LineStyle::dashed_loose())
                            .width(1.8),
                    );
                }
                for (k, pts) in others {
                    pui.line(
                        Line::new(format!("pair #{}", k + 1), pts)
                            .color(crate::ui::colormap::colours(k).0)
                            .width(1.2),
                    );
                }
                if let Some((dist, tube)) = disturbed {
                    pui.line(
                        Line::new("disturbed x vs nominal y", dist)
                            .color(Color32::from_rgb(140, 40, 170))
                            .width(2.0),
                    );
                    pui.line(
                        Line::new("disturbance tube", tube)
                            .color(Color32::from_rgb(140, 40, 170))
                            .style(LineStyle::dashed_dense())
                            .width(1.5),
                    );
                }
                if let Some(t) = violated {
                    pui.vline(
                        VLine::new("first violation", t)
                            .color(Color32::from_rgb(230, 120, 0))
                            .width(2.0),
                    );
                }
            });
        axes.paint(ui, "decay", &resp.transform, room);
    }
}

/// The decay plot's bounds: the pair's time span, the plotted log₁₀ values widened to
/// whole decades where they span three or more (round steps otherwise).
fn decay_bounds(series: &[&[[f64; 2]]], t: &[f64]) -> egui_plot::PlotBounds {
    let (t0, t1) = t
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    let (t0, t1) = if t0 < t1 { (t0, t1) } else { (0.0, 1.0) };
    let (lo, hi) = series
        .iter()
        .flat_map(|s| s.iter())
        .filter(|p| p[1].is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p[1]), b.max(p[1]))
        });
    let [lo, hi] = if hi - lo >= 3.0 {
        [lo.floor(), hi.ceil()]
    } else {
        nice_range(lo, hi)
    };
    egui_plot::PlotBounds::from_min_max([t0, lo], [t1, hi])
}

/// (t, log₁₀ value) points of a plotted distance.
type LogPoints = Vec<[f64; 2]>;

/// The line under the title: the bound's K and c, the fitted rate, where it is violated.
fn bound_caption(pair: &PairResult) -> String {
    let bound = &pair.closed.1;
    let fitted = bound
        .fitted_rate
        .map_or("—".into(), crate::ui::number_short);
    let violation = match bound.violated_at {
        Some(t) => format!(
            "bound violated first at t = {} s",
            crate::ui::number_short(t)
        ),
        None => "bound holds at every sample".into(),
    };
    if pair.backward {
        "backward in time: contraction forward means |x − y| grows as t decreases; the bound is for t ≥ 0".into()
    } else {
        format!(
            "bound K e^(−ct)|x₀ − y₀| with K = {}, c = {}; fitted rate {fitted}; {violation}",
            crate::ui::number(bound.k),
            crate::ui::number(bound.c)
        )
    }
}

/// Other visible pairs of the same system: their switched distance (drawn thinner).
fn other_pairs(model: &Model, pair: &PairResult) -> Vec<(usize, LogPoints)> {
    model
        .pairs
        .list
        .iter()
        .enumerate()
        .filter(|(_, p)| {
            p.visible
                && Some(p.id) != model.pairs.selected
                && std::sync::Arc::ptr_eq(&p.result.system, &pair.system)
        })
        .map(|(k, p)| {
            (
                k,
                log_points(&p.result.closed.0.t, &p.result.closed.0.value),
            )
        })
        .collect()
}

/// The disturbed pair's summary line(s), and its distance and tube as log points.
fn disturbed_ui(
    ui: &mut egui::Ui,
    model: &Model,
    pair: &PairResult,
) -> Option<(LogPoints, LogPoints)> {
    pair.disturbed.as_ref().map(|d| {
        ui.label(crate::ui::plain(&disturbance_summary(d)));
        let fails = model
            .conditions
            .as_ref()
            .is_some_and(|c| std::sync::Arc::ptr_eq(&c.system, &pair.system) && !c.report.holds);
        if fails {
            ui.colored_label(
                ui.visuals().warn_fg_color,
                "the conditions fail for this system, so the tube is not promised",
            );
        }
        (
            log_points(&d.distance.t, &d.distance.value),
            log_points(&d.distance.t, &d.tube),
        )
    })
}

/// K e^(−ct)|x₀ − y₀| at the distance's sample times, as log points.
fn bound_points(dist: &Distance, bound: &Bound) -> Vec<[f64; 2]> {
    let d0 = dist.value.first().copied().unwrap_or(1.0);
    dist.t
        .iter()
        .map(|t| {
            [
                *t,
                (bound.k * d0 * (-bound.c * t).exp()).max(1e-300).log10(),
            ]
        })
        .collect()
}

/// What the disturbance tube says, in one line.
pub fn disturbance_summary(d: &crate::jobs::pairs::DisturbedPair) -> String {
    let verdict = match (d.outside_at, d.left_cd_at) {
        (Some(t), _) => format!("OUTSIDE the tube at t = {} s", crate::ui::number_short(t)),
        (None, Some(t)) => format!(
            "inside the tube until it left C_d at t = {} s (no promise beyond)",
            crate::ui::number_short(t)
        ),
        (None, None) => "inside the tube at every sample".into(),
    };
    format!(
        "disturbance |w| ≤ {} (G = sup|g_w| ≤ {}): tube radius → w̄G/c = {}; the disturbed pair is {verdict}",
        crate::ui::number(d.bound),
        crate::ui::number_short(d.gain),
        crate::ui::number_short(d.bound * d.gain / d.rate)
    )
}

#[cfg(test)]
mod tests {
    use crate::ui::plotctl::log_tick;

    #[test]
    fn decades_read_1e_k_and_ticks_between_them_their_value() {
        assert_eq!(log_tick(-1.0), "1e-1");
        assert_eq!(log_tick(-0.0), "1e0");
        assert_eq!(log_tick(2.0), "1e2");
        // 10^-0.1 = 0.794…, 10^-1.5 = 0.0316…
        assert_eq!(log_tick(-0.1), "7.9e-1");
        assert_eq!(log_tick(-1.5), "3.2e-2");
    }
}
