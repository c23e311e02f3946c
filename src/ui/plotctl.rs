//! Plot control shared by the heatmap and the phase portrait: when the bounds reset (new
//! axes or C_d), typed axis limits, "reset view", and the bounds an exported figure uses
//! (the ones on screen). Box zoom is egui_plot's (drag with the secondary button).

use egui_plot::PlotBounds;

use crate::jobs::analysis::Analysis;

/// What a plot's bounds are relative to: the plotted axes and C_d's ranges on them. When
/// it changes (new axes, a new scenario) the old bounds mean nothing and are reset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlotFrame {
    axes: (usize, usize),
    ranges_bits: [[u64; 2]; 2],
}

impl PlotFrame {
    /// The frame of an analysis.
    pub fn of(an: &Analysis) -> Self {
        let range = |i: usize| an.system.scenario.range(i).map(f64::to_bits);
        Self {
            axes: (an.slice.ax, an.slice.ay),
            ranges_bits: [range(an.slice.ax), range(an.slice.ay)],
        }
    }

    /// Stores this frame as the one drawn; true when it differs from the previous one.
    pub fn replaces(self, drawn: &mut Option<Self>) -> bool {
        drawn.replace(self) != Some(self)
    }
}

/// Bounds bookkeeping of one plot.
#[derive(Debug, Default, Clone)]
pub struct PlotState {
    frame: Option<PlotFrame>,
    /// Bounds to apply on the next frame.
    apply: Option<PlotBounds>,
    /// The bounds shown last frame (interactive only).
    last: Option<PlotBounds>,
    /// The typed limits: x min, x max, y min, y max.
    typed: [f64; 4],
}

impl PlotState {
    /// The bounds the plot must be set to this frame, if any: `home` on the first frame and
    /// whenever the axes or C_d changed, typed limits or a reset once asked for; a figure
    /// uses the bounds on screen (or `home` where there was no screen).
    pub fn bounds(&mut self, an: &Analysis, home: PlotBounds, figure: bool) -> Option<PlotBounds> {
        if figure {
            let frame_same = self.frame == Some(PlotFrame::of(an));
            return Some(self.last.filter(|_| frame_same).unwrap_or(home));
        }
        if PlotFrame::of(an).replaces(&mut self.frame) {
            self.apply = Some(home);
        }
        self.apply.take()
    }

    /// Records the bounds drawn this frame.
    pub fn shown(&mut self, b: PlotBounds) {
        self.last = Some(b);
    }

    /// The bounds on screen, if drawn.
    pub fn last(&self) -> Option<PlotBounds> {
        self.last
    }

    /// Asks for bounds on the next frame.
    pub fn set(&mut self, b: PlotBounds) {
        self.apply = Some(b);
    }

    /// "axes…" (typed limits) and "reset view".
    pub fn controls_ui(&mut self, ui: &mut egui::Ui, home: PlotBounds) {
        let response = ui.menu_button("axes…", |ui| {
            ui.label("axis limits");
            egui::Grid::new("axis-limits").show(ui, |ui| {
                for (row, name) in ["x", "y"].into_iter().enumerate() {
                    ui.label(name);
                    let [lo, hi] = &mut self.typed[2 * row..2 * row + 2] else {
                        unreachable!("two limits per axis")
                    };
                    ui.add(
                        super::text::short_drag(egui::DragValue::new(lo))
                            .speed(0.01)
                            .prefix("from "),
                    );
                    ui.add(
                        super::text::short_drag(egui::DragValue::new(hi))
                            .speed(0.01)
                            .prefix("to "),
                    );
                    ui.end_row();
                }
            });
            let [x0, x1, y0, y1] = self.typed;
            let valid = x1 > x0 && y1 > y0 && self.typed.iter().all(|v| v.is_finite());
            if ui
                .add_enabled(valid, egui::Button::new("set limits"))
                .on_disabled_hover_text("each upper limit must exceed its lower limit")
                .clicked()
            {
                self.apply = Some(PlotBounds::from_min_max([x0, y0], [x1, y1]));
                ui.close();
            }
        });
        // Opening the menu starts from the bounds on screen.
        if response.response.clicked()
            && let Some(b) = self.last
        {
            self.typed = [b.min()[0], b.max()[0], b.min()[1], b.max()[1]];
        }
        if ui
            .button("reset view")
            .on_hover_text("back to C_d (drag: pan, wheel: zoom, right-drag: box zoom)")
            .clicked()
        {
            self.apply = Some(home);
        }
    }
}

/// The x and y ranges of plot bounds.
pub fn ranges(b: &PlotBounds) -> [[f64; 2]; 2] {
    [[b.min()[0], b.max()[0]], [b.min()[1], b.max()[1]]]
}

/// `[lo, hi]` widened outward to multiples of a round step, the finest that makes at most
/// four intervals (so that the range's ticks are its ends and a few round values between),
/// a flat or empty range to one around its value: the y range of a plot of data.
pub fn nice_range(lo: f64, hi: f64) -> [f64; 2] {
    if !(lo.is_finite() && hi.is_finite()) || lo > hi {
        return [0.0, 1.0];
    }
    if hi - lo <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        return [lo - d, hi + d];
    }
    let span = hi - lo;
    let step = nice_steps(span)
        .into_iter()
        .find(|s| (hi / s).ceil() - (lo / s).floor() <= 4.0)
        .unwrap_or(span);
    [(lo / step).floor() * step, (hi / step).ceil() * step]
}

/// Sets `bounds` on the plot when they differ from the ones last set for `id` (the data
/// changed) and always in a figure; between changes the user's pan and zoom stay.
pub fn follow_bounds(pui: &mut egui_plot::PlotUi<'_>, id: &str, bounds: PlotBounds, figure: bool) {
    let key = egui::Id::unique("contraction-lab-followed-bounds").with(id);
    let want = ranges(&bounds);
    let last = pui.ctx().data(|d| d.get_temp::<[[f64; 2]; 2]>(key));
    if figure || last != Some(want) {
        pui.set_plot_bounds(bounds);
        pui.ctx().data_mut(|d| d.insert_temp(key, want));
    }
}

/// The closed polyline of an axis-aligned rectangle.
pub fn rectangle(x: [f64; 2], y: [f64; 2]) -> Vec<[f64; 2]> {
    vec![
        [x[0], y[0]],
        [x[1], y[0]],
        [x[1], y[1]],
        [x[0], y[1]],
        [x[0], y[0]],
    ]
}

/// How an axis's values read: as they are, or as the powers of ten they are the
/// logarithms of (the decay plot's log₁₀ distance).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// The value itself.
    Linear,
    /// 10^value.
    Log10,
}

/// One drawn tick label: the value it marks, its text and where it was painted.
#[derive(Debug, Clone, PartialEq)]
pub struct TickLabel {
    /// The axis value (for [`Scale::Log10`], the exponent).
    pub value: f64,
    /// What it reads.
    pub text: String,
    /// Its rectangle on screen.
    pub rect: egui::Rect,
}

/// The tick labels one plot drew in a pass: per axis (x, y), with the plot's frame and
/// the range each axis shows.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotTicks {
    /// The plot's id source (`"heatmap"`, `"time-x"`, …).
    pub plot: String,
    /// The data area.
    pub frame: egui::Rect,
    /// The x and y ranges shown.
    pub range: [[f64; 2]; 2],
    /// The x and y tick labels.
    pub labels: [Vec<TickLabel>; 2],
}

#[cfg(test)]
mod tick_tests {
    use super::*;

    #[test]
    fn tick_texts_have_the_steps_decimals() {
        assert_eq!(tick_text(-7.5, 2.5, Scale::Linear), "-7.5");
        assert_eq!(tick_text(0.5, 0.25, Scale::Linear), "0.50");
        assert_eq!(tick_text(1.2000000000000002, 0.2, Scale::Linear), "1.2");
        assert_eq!(tick_text(-5.0, 5.0, Scale::Linear), "-5");
        assert_eq!(tick_text(1e-17, 0.1, Scale::Linear), "0");
        assert_eq!(nice_range(0.0, 2.4), [0.0, 3.0]);
        assert_eq!(nice_range(-18.3, 0.0), [-20.0, 0.0]);
    }

    #[test]
    fn four_labels_fit_a_short_axis() {
        let t = choose_ticks(
            [-10.0, 0.0],
            84.0,
            Y_SPACING,
            [22.0, 7.5],
            Scale::Linear,
            &|_| 15.0,
            &|t| 6.0 * t.len() as f32,
            f32::INFINITY,
        );
        assert!(t.len() >= 4, "{t:?}");
    }
}

#[derive(Clone, Default)]
struct TickLog {
    pass: u64,
    plots: Vec<PlotTicks>,
}

fn tick_log_id() -> egui::Id {
    egui::Id::unique("contraction-lab-tick-labels")
}

/// The tick labels every plot drew in the context's latest pass (what a test or a figure's
/// reader checks: how many, whether the ends are labelled, whether any overlap).
pub fn drawn_ticks(ctx: &egui::Context) -> Vec<PlotTicks> {
    ctx.data(|d| d.get_temp::<TickLog>(tick_log_id()))
        .map(|l| l.plots)
        .unwrap_or_default()
}

/// The label of a tick at log₁₀ v = `m`: `1eK` at a decade, else v itself in two digits (a
/// short range gets ticks between decades, which `1e{m:.0}` labelled all alike).
pub fn log_tick(m: f64) -> String {
    // + 0.0 turns −0 into 0 ("1e0", not "1e-0").
    let k = m.round() + 0.0;
    if (m - k).abs() < 1e-9 {
        format!("1e{k:.0}")
    } else {
        format!("{:.1e}", 10f64.powf(m))
    }
}

/// The shortest text that tells a tick of `step` apart from its neighbours.
fn tick_text(v: f64, step: f64, scale: Scale) -> String {
    if scale == Scale::Log10 {
        return log_tick(v);
    }
    let v = if v.abs() < step * 1e-9 { 0.0 } else { v };
    let mag = v.abs().max(step);
    if !(1e-4..1e6).contains(&mag) {
        return super::text::number_short(v);
    }
    // As many decimals as the step has (2.5 needs one, 0.25 two).
    let decimals = (0..12)
        .find(|d| {
            let scaled = step * 10f64.powi(*d);
            (scaled - scaled.round()).abs() < 1e-6 * scaled.max(1.0)
        })
        .unwrap_or(12) as usize;
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".into()
    } else {
        s
    }
}

/// The text of an axis end (its exact value, to the digits that carry meaning).
fn end_text(v: f64, scale: Scale) -> String {
    match scale {
        Scale::Linear => super::text::number_short(v),
        Scale::Log10 => log_tick(v),
    }
}

/// Steps 1, 2, 2.5, 5 × 10^k from fine to coarse, covering `span`.
fn nice_steps(span: f64) -> Vec<f64> {
    let top = span.log10().ceil() as i32;
    let mut out = Vec::new();
    for e in (top - 4)..=top {
        for m in [1.0, 2.0, 2.5, 5.0] {
            out.push(m * 10f64.powi(e));
        }
    }
    out
}

/// One axis's labels: the two ends of `[lo, hi]` always, and the multiples of the finest
/// step whose labels keep `min_spacing` between their centres and `gap` between their
/// edges (interior labels too close to an end are dropped). `extent(text)` is a label's
/// size along the axis, `across(text)` across it (at most `max_across`); an end label
/// is centred on its end where it may stick out by `overhang` (at lo, at hi), else moved
/// inside. Returns
/// (value, text, centre offset from the `lo` end along the axis).
#[allow(clippy::too_many_arguments)]
fn choose_ticks(
    [lo, hi]: [f64; 2],
    len: f32,
    min_spacing: f32,
    overhang: [f32; 2],
    scale: Scale,
    extent: &dyn Fn(&str) -> f32,
    across: &dyn Fn(&str) -> f32,
    max_across: f32,
) -> Vec<(f64, String, f32)> {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0 && len > 1.0) {
        return Vec::new();
    }
    let px = |v: f64| ((v - lo) / span) as f32 * len;
    let clamp_centre = |c: f32, e: f32| {
        let lo = e / 2.0 - overhang[0];
        c.clamp(lo, (len - e / 2.0 + overhang[1]).max(lo))
    };
    let ends = [(lo, end_text(lo, scale)), (hi, end_text(hi, scale))];
    let mut best: Option<Vec<(f64, String, f32)>> = None;
    for (min_spacing, gap) in [(min_spacing, 10.0f32), (0.0, 4.0)] {
        for step in nice_steps(span) {
            // A log axis over decades is labelled at decades.
            if scale == Scale::Log10 && span >= 3.0 && step < 1.0 {
                continue;
            }
            let (k0, k1) = ((lo / step).ceil() as i64, (hi / step).floor() as i64);
            if k1 - k0 > 40 {
                continue;
            }
            let mut labels: Vec<(f64, String, f32)> = ends
                .iter()
                .map(|(v, t)| (*v, t.clone(), clamp_centre(px(*v), extent(t))))
                .collect();
            let interval = |(c, t): (f32, &str)| {
                let e = extent(t);
                (c - e / 2.0, c + e / 2.0)
            };
            let (_, lo_end) = interval((labels[0].2, &labels[0].1));
            let (hi_start, _) = interval((labels[1].2, &labels[1].1));
            if lo_end + gap > hi_start {
                // Only one end fits.
                labels.truncate(1);
                if best.as_ref().is_none_or(|b| b.is_empty()) {
                    best = Some(labels);
                }
                continue;
            }
            let mut interior: Vec<(f64, String, f32)> = Vec::new();
            let mut ok = true;
            for k in k0..=k1 {
                let v = k as f64 * step;
                if (v - lo).abs() < step * 1e-6 || (hi - v).abs() < step * 1e-6 {
                    continue;
                }
                let t = tick_text(v, step, scale);
                let c = px(v);
                let (a, b) = interval((c, &t));
                if a < lo_end + gap || b + gap > hi_start {
                    continue;
                }
                if let Some(prev) = interior.last() {
                    let (_, pb) = interval((prev.2, &prev.1));
                    if a < pb + gap || c - prev.2 < min_spacing || t == prev.1 {
                        ok = false;
                        break;
                    }
                }
                interior.push((v, t, c));
            }
            if !ok {
                continue;
            }
            let top = labels.pop();
            let all: Vec<(f64, String, f32)> =
                labels.into_iter().chain(interior).chain(top).collect();
            if all.iter().any(|(_, t, _)| across(t) > max_across) {
                continue;
            }
            let better = best.as_ref().is_none_or(|b| all.len() > b.len());
            if all.len() >= 4 {
                return all;
            }
            if better {
                best = Some(all);
            }
        }
    }
    best.unwrap_or_default()
}

/// Space around a plot for its tick labels: the x axis's height and the y axis's width,
/// the same for plots stacked on one time axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisRoom {
    /// Height under the data area (tick marks, labels and the x title).
    pub x_height: f32,
    /// Width left of the data area (the y title and labels).
    pub y_width: f32,
    /// Free room above the data area that the top y label may reach into (space the view
    /// left there).
    pub top: f32,
}

/// Tick labels drawn by the playground instead of egui_plot's: at least four per axis
/// where the plot has the room, both ends of the range labelled (the end labels kept
/// inside the data area's extent), never overlapping each other or the other axis's.
#[derive(Debug, Clone)]
pub struct Axes {
    titles: [String; 2],
    scales: [Scale; 2],
    /// False for a plot stacked over another on the same x axis (tick marks only).
    x_labels: bool,
}

/// Least distance between the centres of neighbouring tick labels, x and y (relaxed to
/// their not overlapping where four labels would not fit otherwise).
const X_SPACING: f32 = 70.0;
const Y_SPACING: f32 = 36.0;

const TICK_LEN: f32 = 3.0;
/// Room between the y labels and the rotated y title.
const Y_TITLE_ROOM: f32 = 1.25;

impl Axes {
    /// Linear axes with these titles.
    pub fn new(x_title: impl Into<String>, y_title: impl Into<String>) -> Self {
        Self {
            titles: [x_title.into(), y_title.into()],
            scales: [Scale::Linear; 2],
            x_labels: true,
        }
    }

    /// Tick marks on x without labels: for a plot stacked over one that labels the same x
    /// axis.
    pub fn shared_x(mut self) -> Self {
        self.x_labels = false;
        self
    }

    /// The y values are log₁₀ of what the labels read.
    pub fn log_y(mut self) -> Self {
        self.scales[1] = Scale::Log10;
        self
    }

    fn font(ui: &egui::Ui) -> egui::FontId {
        egui::TextStyle::Body.resolve(ui.style())
    }

    fn size(ui: &egui::Ui, text: &str) -> egui::Vec2 {
        let font = Self::font(ui);
        ui.fonts_mut(|f| f.layout_no_wrap(text.to_string(), font, egui::Color32::BLACK))
            .size()
    }

    /// The room a plot of `size` showing `range` (x, y) needs for its labels.
    pub fn room(&self, ui: &egui::Ui, range: [[f64; 2]; 2], size: egui::Vec2) -> AxisRoom {
        let row = ui.text_style_height(&egui::TextStyle::Body);
        let x_title = if self.titles[0].is_empty() {
            0.0
        } else {
            row * (1.0 + 0.25)
        };
        let x_labels = if self.x_labels { row + 2.0 } else { 0.0 };
        let x_height = TICK_LEN + 2.0 + x_labels + x_title;
        let h = (size.y - x_height).max(10.0);
        // Wide enough for the labels of any step the plot may be labelled at (the bounds
        // and the height on screen differ a little from these).
        let row = row.max(1.0);
        let [lo, hi] = range[1];
        let mut widest = Self::size(ui, "-10").x;
        if hi > lo && (hi - lo).is_finite() {
            let most = (h / row) as i64 + 2;
            widest = widest
                .max(Self::size(ui, &end_text(lo, self.scales[1])).x)
                .max(Self::size(ui, &end_text(hi, self.scales[1])).x);
            for step in nice_steps(hi - lo) {
                let (k0, k1) = ((lo / step).ceil() as i64, (hi / step).floor() as i64);
                if k1 - k0 > most.min(40) {
                    continue;
                }
                for k in k0..=k1 {
                    let t = tick_text(k as f64 * step, step, self.scales[1]);
                    widest = widest.max(Self::size(ui, &t).x);
                }
            }
        }
        AxisRoom {
            x_height,
            y_width: self.title_room(ui) + widest + TICK_LEN + 4.0,
            top: 0.0,
        }
    }

    fn title_room(&self, ui: &egui::Ui) -> f32 {
        if self.titles[1].is_empty() {
            2.0
        } else {
            ui.text_style_height(&egui::TextStyle::Body) * Y_TITLE_ROOM
        }
    }

    /// `plot` with these axes' titles and room, egui_plot's own tick labels off.
    pub fn apply<'a>(&self, plot: egui_plot::Plot<'a>, room: AxisRoom) -> egui_plot::Plot<'a> {
        plot.custom_x_axes(vec![
            egui_plot::AxisHints::new_x()
                .label(self.titles[0].clone())
                .formatter(|_, _| String::new())
                .min_thickness(room.x_height),
        ])
        .custom_y_axes(vec![
            egui_plot::AxisHints::new_y()
                .label(self.titles[1].clone())
                .formatter(|_, _| String::new())
                .min_thickness(room.y_width),
        ])
    }

    /// Paints the tick labels of the plot `name` drawn with `transform` and records them
    /// ([`drawn_ticks`]).
    pub fn paint(
        &self,
        ui: &egui::Ui,
        name: &str,
        transform: &egui_plot::PlotTransform,
        room: AxisRoom,
    ) {
        let frame = *transform.frame();
        let b = transform.bounds();
        let range = [[b.min()[0], b.max()[0]], [b.min()[1], b.max()[1]]];
        let font = Self::font(ui);
        let colour = ui.visuals().text_color();
        let stroke = egui::Stroke::new(1.0, ui.visuals().weak_text_color());
        let painter = ui.painter();
        let mut labels: [Vec<TickLabel>; 2] = [Vec::new(), Vec::new()];
        let x_ticks = choose_ticks(
            range[0],
            frame.width(),
            X_SPACING,
            [0.0, 0.0],
            self.scales[0],
            &|t| Self::size(ui, t).x,
            &|t| Self::size(ui, t).y,
            f32::INFINITY,
        );
        for (v, text, c) in x_ticks {
            let x = transform.position_from_point_x(v);
            painter.line_segment(
                [
                    egui::pos2(x, frame.bottom()),
                    egui::pos2(x, frame.bottom() + TICK_LEN),
                ],
                stroke,
            );
            if !self.x_labels {
                continue;
            }
            let galley = painter.layout_no_wrap(text.clone(), font.clone(), colour);
            let pos = egui::pos2(
                frame.left() + c - galley.size().x / 2.0,
                frame.bottom() + TICK_LEN + 2.0,
            );
            let rect = egui::Rect::from_min_size(pos, galley.size());
            painter.galley(pos, galley, colour);
            labels[0].push(TickLabel {
                value: v,
                text,
                rect,
            });
        }
        let max_width = room.y_width - self.title_room(ui) - TICK_LEN - 4.0;
        let y_ticks = choose_ticks(
            range[1],
            frame.height(),
            Y_SPACING,
            // The lowest label may reach into the x axis's room, left of its labels.
            [room.x_height, room.top],
            self.scales[1],
            &|t| Self::size(ui, t).y,
            &|t| Self::size(ui, t).x,
            max_width + 0.5,
        );
        for (v, text, c) in y_ticks {
            let y = transform.position_from_point_y(v);
            painter.line_segment(
                [
                    egui::pos2(frame.left() - TICK_LEN, y),
                    egui::pos2(frame.left(), y),
                ],
                stroke,
            );
            let galley = painter.layout_no_wrap(text.clone(), font.clone(), colour);
            let pos = egui::pos2(
                frame.left() - TICK_LEN - 2.0 - galley.size().x,
                frame.bottom() - c - galley.size().y / 2.0,
            );
            let rect = egui::Rect::from_min_size(pos, galley.size());
            painter.galley(pos, galley, colour);
            labels[1].push(TickLabel {
                value: v,
                text,
                rect,
            });
        }
        let pass = ui.ctx().cumulative_pass_nr();
        let record = PlotTicks {
            plot: name.to_string(),
            frame,
            range,
            labels,
        };
        ui.ctx().data_mut(|d| {
            let log = d.get_temp_mut_or_default::<TickLog>(tick_log_id());
            if log.pass != pass {
                log.pass = pass;
                log.plots.clear();
            }
            log.plots.retain(|p| p.plot != record.plot);
            log.plots.push(record);
        });
    }
}
