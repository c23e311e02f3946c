//! The direction field of the phase portrait: arrows on a grid (of equal length, or scaled
//! by |f|) and streamlines, short curves integrated along the field from a grid of seeds,
//! computed once per analysis a few at a time within a frame's budget.

use std::sync::Arc;

use egui::Color32;
use egui_plot::{Arrows, Line};
use web_time::Instant;

use super::Polyline;
use crate::core::analysis::Slice;
use crate::core::model::system::{Field, System};
use crate::jobs::analysis::Analysis;

/// How long the arrows are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum ArrowLength {
    /// All the same length: the direction only.
    #[default]
    Uniform,
    /// Proportional to |f| (in the plot's units per cell), the longest filling its cell.
    Scaled,
}

impl ArrowLength {
    /// Both modes, in the order a menu lists them.
    pub const ALL: [ArrowLength; 2] = [ArrowLength::Uniform, ArrowLength::Scaled];

    /// The mode as the menu says it.
    pub fn label(self) -> &'static str {
        match self {
            ArrowLength::Uniform => "uniform length",
            ArrowLength::Scaled => "length by |f|",
        }
    }
}

/// Seeds of the streamlines per axis.
pub const STREAMLINE_SEEDS: usize = 16;
/// Steps each way from a seed.
const STREAMLINE_STEPS: usize = 12;
/// Length each way from a seed, in seed cells (the window's width and height scaled to 1).
const STREAMLINE_HALF: f64 = 0.8;

/// The field shown in the plotted plane at a point of it (the other states at the slice's
/// base): closed loop (F⁺ where H > 0, F⁻ elsewhere) or open loop. None where it is not
/// finite.
pub fn plane_field<'a>(
    sys: &'a System,
    slice: &Slice,
    closed_loop: bool,
) -> impl FnMut([f64; 2]) -> Option<[f64; 2]> + 'a {
    let mut ev = sys.evaluator();
    let (mut dx, mut u) = (vec![0.0; sys.n], vec![0.0; sys.m]);
    let (base, ax, ay) = (slice.base.clone(), slice.ax, slice.ay);
    let mut x = base;
    move |p: [f64; 2]| {
        x[ax] = p[0];
        x[ay] = p[1];
        let which = if !closed_loop {
            Field::Open
        } else if ev.h_value(&x) > 0.0 {
            Field::Plus
        } else {
            Field::Minus
        };
        ev.field(which, &x, &mut dx, &mut u);
        let v = [dx[ax], dx[ay]];
        (v[0].is_finite() && v[1].is_finite()).then_some(v)
    }
}

/// The field on a `per_axis`² grid of the slice (cell centres), as (origins, tips): arrows
/// centred on their points, 0.8 of a cell long ([`ArrowLength::Uniform`]) or up to that
/// long in proportion to |f| measured in cells per unit time ([`ArrowLength::Scaled`]).
/// Points where the field is zero or not finite have no arrow.
pub fn field_arrows(
    sys: &System,
    slice: &Slice,
    closed_loop: bool,
    per_axis: usize,
    length: ArrowLength,
) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let k = per_axis.max(1);
    let mut field = plane_field(sys, slice, closed_loop);
    let (cw, ch) = (
        (slice.x[1] - slice.x[0]) / k as f64,
        (slice.y[1] - slice.y[0]) / k as f64,
    );
    // (centre, the field in cells per unit time, its length).
    let mut samples = Vec::with_capacity(k * k);
    for iy in 0..k {
        for ix in 0..k {
            let p = [
                slice.x[0] + (ix as f64 + 0.5) * cw,
                slice.y[0] + (iy as f64 + 0.5) * ch,
            ];
            let Some(v) = field(p) else { continue };
            let (vx, vy) = (v[0] / cw, v[1] / ch);
            let len = vx.hypot(vy);
            if len.is_finite() && len > 0.0 {
                samples.push((p, [vx, vy], len));
            }
        }
    }
    let longest = samples.iter().map(|s| s.2).fold(0.0, f64::max);
    let mut origins = Vec::with_capacity(samples.len());
    let mut tips = Vec::with_capacity(samples.len());
    for (p, [vx, vy], len) in samples {
        let s = match length {
            ArrowLength::Uniform => 0.8 / len,
            ArrowLength::Scaled => 0.8 / longest,
        };
        origins.push([p[0] - 0.5 * vx * s * cw, p[1] - 0.5 * vy * s * ch]);
        tips.push([p[0] + 0.5 * vx * s * cw, p[1] + 0.5 * vy * s * ch]);
    }
    (origins, tips)
}

/// A streamline through `seed`: the field's orbit followed `steps` classical Runge–Kutta
/// steps of arc length `step` each way (arc length measured in the plane scaled by
/// `scale`, so that it looks the same on any window), as one path from the backward end
/// through the seed to the forward end. It stops early where the field vanishes, is not
/// finite or turns back on itself within a step (an equilibrium, or Σ where the two fields
/// oppose).
pub fn streamline(
    field: &mut impl FnMut([f64; 2]) -> Option<[f64; 2]>,
    seed: [f64; 2],
    scale: [f64; 2],
    step: f64,
    steps: usize,
) -> Polyline {
    let mut halves: [Polyline; 2] = [Vec::new(), Vec::new()];
    for (half, sign) in halves.iter_mut().zip([-1.0, 1.0]) {
        // The unit direction in scaled coordinates at a point of the plane.
        let mut dir = |p: [f64; 2]| -> Option<[f64; 2]> {
            let v = field(p)?;
            let (a, b) = (v[0] / scale[0], v[1] / scale[1]);
            let n = a.hypot(b);
            (n.is_finite() && n > 0.0).then(|| [sign * a / n, sign * b / n])
        };
        let mut p = seed;
        let mut last: Option<[f64; 2]> = None;
        for _ in 0..steps {
            let at = |p: [f64; 2], k: [f64; 2], h: f64| {
                [p[0] + h * k[0] * scale[0], p[1] + h * k[1] * scale[1]]
            };
            let Some(k1) = dir(p) else { break };
            if last.is_some_and(|l| l[0] * k1[0] + l[1] * k1[1] < 0.0) {
                break;
            }
            let Some(k2) = dir(at(p, k1, 0.5 * step)) else {
                break;
            };
            let Some(k3) = dir(at(p, k2, 0.5 * step)) else {
                break;
            };
            let Some(k4) = dir(at(p, k3, step)) else {
                break;
            };
            let k = [
                (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]) / 6.0,
                (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]) / 6.0,
            ];
            if k1[0] * k4[0] + k1[1] * k4[1] < 0.0 {
                break;
            }
            p = at(p, k, step);
            last = Some(k1);
            half.push(p);
        }
    }
    let [back, forward] = halves;
    back.into_iter()
        .rev()
        .chain(std::iter::once(seed))
        .chain(forward)
        .collect()
}

/// The arrows of one analysis and setting, kept while they stay the same.
#[derive(Default)]
pub struct ArrowCache {
    key: Option<(Arc<Analysis>, bool, usize, ArrowLength)>,
    /// (origins, tips), as [`field_arrows`] gives them.
    pub arrows: (Vec<[f64; 2]>, Vec<[f64; 2]>),
}

impl ArrowCache {
    /// The arrows for the analysis's slice and these settings, computed when they change.
    pub fn get(
        &mut self,
        an: &Arc<Analysis>,
        closed_loop: bool,
        per_axis: usize,
        length: ArrowLength,
    ) -> &(Vec<[f64; 2]>, Vec<[f64; 2]>) {
        let same = self.key.as_ref().is_some_and(|(a, c, k, l)| {
            Arc::ptr_eq(a, an) && *c == closed_loop && *k == per_axis && *l == length
        });
        if !same {
            self.arrows = if per_axis == 0 {
                (Vec::new(), Vec::new())
            } else {
                field_arrows(&an.system, &an.slice, closed_loop, per_axis, length)
            };
            self.key = Some((Arc::clone(an), closed_loop, per_axis, length));
        }
        &self.arrows
    }
}

/// What the streamlines were computed for.
#[derive(Clone)]
struct Key {
    analysis: Arc<Analysis>,
    closed_loop: bool,
}

/// The streamlines of one analysis and field, computed a few at a time.
#[derive(Default)]
pub struct Streamlines {
    key: Option<Key>,
    next: usize,
    /// The finished ones, in seed order (rows from the bottom).
    pub lines: Vec<Polyline>,
}

impl Streamlines {
    /// Continues (or restarts, for another analysis or field) until every seed has its
    /// streamline or `deadline` passes (at least one streamline a call); true when done.
    pub fn advance(
        &mut self,
        an: &Arc<Analysis>,
        closed_loop: bool,
        deadline: Option<Instant>,
    ) -> bool {
        let same = self
            .key
            .as_ref()
            .is_some_and(|k| Arc::ptr_eq(&k.analysis, an) && k.closed_loop == closed_loop);
        if !same {
            *self = Self {
                key: Some(Key {
                    analysis: Arc::clone(an),
                    closed_loop,
                }),
                next: 0,
                lines: Vec::new(),
            };
        }
        let k = STREAMLINE_SEEDS;
        if self.next >= k * k {
            return true;
        }
        let slice = &an.slice;
        let scale = [slice.x[1] - slice.x[0], slice.y[1] - slice.y[0]];
        let mut field = plane_field(&an.system, slice, closed_loop);
        let cell = 1.0 / k as f64;
        let step = STREAMLINE_HALF * cell / STREAMLINE_STEPS as f64;
        while self.next < k * k {
            let (ix, iy) = (self.next % k, self.next / k);
            let seed = [
                slice.x[0] + (ix as f64 + 0.5) * cell * scale[0],
                slice.y[0] + (iy as f64 + 0.5) * cell * scale[1],
            ];
            let line = streamline(&mut field, seed, scale, step, STREAMLINE_STEPS);
            if line.len() > 1 {
                self.lines.push(line);
            }
            self.next += 1;
            if deadline.is_some_and(|d| Instant::now() >= d) {
                break;
            }
        }
        self.next >= k * k
    }
}

/// The streamlines, thin, each with an arrowhead at its forward end.
pub fn draw_streamlines(pui: &mut egui_plot::PlotUi<'_>, lines: &[Polyline]) {
    let colour = Color32::from_gray(140);
    let (mut origins, mut tips) = (Vec::new(), Vec::new());
    for l in lines {
        pui.line(
            Line::new("streamlines", l.clone())
                .color(colour)
                .width(1.0)
                .allow_hover(false),
        );
        if let [.., a, b] = l.as_slice() {
            origins.push(*a);
            tips.push(*b);
        }
    }
    if !origins.is_empty() {
        pui.arrows(
            Arrows::new("streamlines", origins, tips)
                .color(colour)
                .tip_length(6.0),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::scenario::Scenario;

    fn system(toml: &str) -> System {
        System::new(&Scenario::from_toml(toml).unwrap()).unwrap()
    }

    const ROTATION: &str = "states = [\"x1\", \"x2\"]\nf = [\"x2\", \"-x1\"]\n\
        [region]\nx1 = [-2.0, 2.0]\nx2 = [-2.0, 2.0]\n";

    #[test]
    fn the_arrow_count_follows_the_arrows_per_axis_setting() {
        // f = (1, x1) never vanishes: one arrow per grid point.
        let sys = system("states = [\"x1\", \"x2\"]\nf = [\"1\", \"x1\"]\n");
        let slice = Slice::from_system(&sys);
        for k in [5, 12, 21, 40] {
            for mode in ArrowLength::ALL {
                let (o, t) = field_arrows(&sys, &slice, false, k, mode);
                assert_eq!((o.len(), t.len()), (k * k, k * k), "{k} {mode:?}");
            }
        }
    }

    #[test]
    fn scaled_arrows_are_as_long_as_the_field_and_uniform_ones_all_alike() {
        let sys = system(ROTATION);
        let slice = Slice::from_system(&sys);
        let len = |o: &[f64; 2], t: &[f64; 2]| (t[0] - o[0]).hypot(t[1] - o[1]);
        let (o, t) = field_arrows(&sys, &slice, false, 10, ArrowLength::Uniform);
        let first = len(&o[0], &t[0]);
        assert!(
            o.iter()
                .zip(&t)
                .all(|(o, t)| (len(o, t) - first).abs() < 1e-12)
        );
        // |f| = |x| for the rotation: the arrow's length over its centre's radius is one
        // constant, the longest 0.8 of a cell.
        let (o, t) = field_arrows(&sys, &slice, false, 10, ArrowLength::Scaled);
        let ratios: Vec<f64> = o
            .iter()
            .zip(&t)
            .map(|(o, t)| {
                let c = [0.5 * (o[0] + t[0]), 0.5 * (o[1] + t[1])];
                len(o, t) / c[0].hypot(c[1])
            })
            .collect();
        assert!(
            ratios.iter().all(|r| (r - ratios[0]).abs() < 1e-12),
            "{ratios:?}"
        );
        let longest = o.iter().zip(&t).map(|(o, t)| len(o, t)).fold(0.0, f64::max);
        assert!((longest - 0.8 * 0.4).abs() < 1e-12, "{longest}");
    }

    #[test]
    fn streamlines_of_a_rotation_keep_their_radius() {
        let sys = system(ROTATION);
        let slice = Slice::from_system(&sys);
        let mut field = plane_field(&sys, &slice, true);
        for seed in [[1.0, 0.0], [0.3, -1.2], [-1.7, 0.4]] {
            let r0 = f64::hypot(seed[0], seed[1]);
            let line = streamline(&mut field, seed, [4.0, 4.0], 0.01, 20);
            assert_eq!(line.len(), 41);
            assert_eq!(line[20], seed);
            for p in &line {
                assert!((p[0].hypot(p[1]) - r0).abs() < 1e-9 * r0, "{p:?} {r0}");
            }
            // 40 steps of arc length 0.01 in the plane scaled by 4: the chords come to a
            // little less than the arc.
            let chords: f64 = line
                .windows(2)
                .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
                .sum();
            assert!(chords < 1.6 && chords > 1.6 * (1.0 - 1e-3), "{chords}");
        }
        // Clockwise: x2' = −x1 < 0 at (1, 0), so the forward end is below the seed there.
        let line = streamline(&mut field, [1.0, 0.0], [4.0, 4.0], 0.01, 20);
        assert!(
            line[40][1] < 0.0 && line[0][1] > 0.0,
            "{:?}",
            (line[0], line[40])
        );
    }

    #[test]
    fn a_streamline_stops_at_an_equilibrium_instead_of_crossing_it() {
        // x' = −x: every orbit runs into the origin; from (0.02, 0) forward, it stops there.
        let sys = system("states = [\"x1\", \"x2\"]\nf = [\"-x1\", \"-x2\"]\n");
        let slice = Slice::from_system(&sys);
        let mut field = plane_field(&sys, &slice, false);
        let line = streamline(&mut field, [0.02, 0.0], [1.0, 1.0], 0.01, 20);
        assert!(line.iter().all(|p| p[0] > -0.01), "{line:?}");
    }

    #[test]
    fn streamlines_stop_at_the_frames_deadline_and_finish_over_frames() {
        let sys = Arc::new(system(ROTATION));
        let an = Arc::new(super::super::testing::analysed(&sys, 32));
        let mut s = Streamlines::default();
        // A deadline already passed: one streamline a call.
        assert!(!s.advance(&an, true, Some(Instant::now())));
        assert_eq!(s.lines.len(), 1);
        let mut calls = 1;
        while !s.advance(&an, true, Some(Instant::now())) {
            calls += 1;
        }
        assert_eq!(calls + 1, STREAMLINE_SEEDS * STREAMLINE_SEEDS);
        // Done, and kept for the same analysis; a new field starts over.
        assert!(s.advance(&an, true, None));
        assert!(!s.advance(&an, false, Some(Instant::now())));
        assert!(s.advance(&an, false, None));
        assert!(s.lines.len() > STREAMLINE_SEEDS * STREAMLINE_SEEDS / 2);
    }
}
