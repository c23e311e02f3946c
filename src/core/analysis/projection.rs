//! The whole box seen from a plane (n > 2): at each point of a window of two states, the
//! worst μ over the other states' ranges in C_d, sampled, and whether some hidden state
//! breaks condition 1 or 2 there. The samples are evidence, as every grid here; the proof
//! that a cell holds for every hidden state is the interval guard's (`verify::guard`).
//!
//! Each hidden sample is a slice of the window with the hidden states at the sample's
//! values, so the μ's are those of [`mu_row`] and [`h_row`], the slice maps' own code.

use super::grid::{Grid, Slice, h_row, lerp, mu_row};
use crate::core::model::system::{Loop, System};

/// Samples of the hidden states: the states not plotted, each at `per_axis` points spanning
/// its range in C_d (the ends included).
#[derive(Debug, Clone, PartialEq)]
pub struct Hidden {
    /// The hidden states' indices.
    pub axes: Vec<usize>,
    /// Points per hidden axis.
    pub per_axis: usize,
    /// The ranges in C_d, per hidden axis.
    pub ranges: Vec<[f64; 2]>,
    /// The hidden states C_d fixes (a degenerate range): each at its value.
    pub fixed: Vec<(usize, f64)>,
}

impl Hidden {
    /// The states of `sys` that `slice` does not plot, sampled so that a map of `points`
    /// points evaluates about `budget` states (at least 3 per axis, at most 65).
    pub fn for_window(sys: &System, slice: &Slice, points: usize, budget: usize) -> Self {
        // C_d as the certifier and the conditions check have it: a state without a range
        // (not plotted by the scenario's view) sits at its fixed value, like the slice.
        let region = sys.scenario.region_box();
        let axes: Vec<usize> = (0..sys.n)
            .filter(|&i| i != slice.ax && i != slice.ay && region[i][1] > region[i][0])
            .collect();
        let per_sample = (budget / points.max(1)).max(1) as f64;
        let per_axis = if axes.is_empty() {
            1
        } else {
            (per_sample.powf(1.0 / axes.len() as f64).floor() as usize).clamp(3, 65)
        };
        let ranges = axes.iter().map(|&i| region[i]).collect();
        let fixed = (0..sys.n)
            .filter(|&i| i != slice.ax && i != slice.ay && region[i][1] <= region[i][0])
            .map(|i| (i, region[i][0]))
            .collect();
        Self {
            axes,
            per_axis,
            ranges,
            fixed,
        }
    }

    /// Number of hidden samples.
    pub fn len(&self) -> usize {
        self.per_axis.pow(self.axes.len() as u32)
    }

    /// Whether there is no sample (never: without hidden states there is one, the slice).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The hidden states' values of sample `k` (in the order of [`Self::axes`]).
    pub fn values(&self, mut k: usize) -> Vec<f64> {
        self.ranges
            .iter()
            .map(|&r| {
                let i = k % self.per_axis;
                k /= self.per_axis;
                lerp(r, i, self.per_axis)
            })
            .collect()
    }

    /// The slice of the window with the hidden states at sample `k`.
    fn slice(&self, window: &Slice, k: usize) -> Slice {
        let mut s = window.clone();
        for &(axis, v) in &self.fixed {
            s.base[axis] = v;
        }
        for (&axis, v) in self.axes.iter().zip(self.values(k)) {
            s.base[axis] = v;
        }
        s
    }
}

/// The worst over the hidden states at each point of a window, `values[iy * nx + ix]` as in
/// a [`Grid`].
#[derive(Debug, Clone, PartialEq)]
pub struct Projection {
    /// The window (its hidden states' values are those of the slice it was asked for; the
    /// maps do not depend on them).
    pub slice: Slice,
    /// The samples.
    pub hidden: Hidden,
    /// max μ(∂f/∂x) over the hidden samples.
    pub open: Grid,
    /// max μ(∂F⁺/∂x) over the hidden samples in S̄⁺ (H ≥ 0); −∞ where none is.
    pub plus: Grid,
    /// max μ(∂F⁻/∂x) over the hidden samples in S̄⁻ (H ≤ 0); −∞ where none is.
    pub minus: Grid,
    /// The sample where μ of the open loop is largest (for the hover).
    pub open_at: Vec<u32>,
    /// The sample where μ of the closed loop (F⁺ on S̄⁺, F⁻ on S̄⁻) is largest.
    pub closed_at: Vec<u32>,
    /// Points where some sample is undefined (NaN or ±∞: the maps are NaN there).
    pub undefined: usize,
}

/// One row's worst values over every hidden sample.
#[derive(Debug, Clone)]
pub struct WorstRow {
    open: Vec<f64>,
    plus: Vec<f64>,
    minus: Vec<f64>,
    open_at: Vec<u32>,
    closed_at: Vec<u32>,
}

/// Row `iy` of the projection of `window` (an `nx`×`ny` map) over the samples `hidden`.
pub fn worst_row(
    sys: &System,
    window: &Slice,
    hidden: &Hidden,
    (nx, ny): (usize, usize),
    iy: usize,
) -> WorstRow {
    let mut out = WorstRow {
        open: vec![f64::NEG_INFINITY; nx],
        plus: vec![f64::NEG_INFINITY; nx],
        minus: vec![f64::NEG_INFINITY; nx],
        open_at: vec![0; nx],
        closed_at: vec![0; nx],
    };
    let mut closed = vec![f64::NEG_INFINITY; nx];
    let mut scratch = sys.jacobian_program(Loop::Open).scratch();
    let (mut open, mut plus, mut minus, mut h) =
        (vec![0.0; nx], vec![0.0; nx], vec![0.0; nx], vec![0.0; nx]);
    for k in 0..hidden.len() {
        let s = hidden.slice(window, k);
        mu_row(sys, Loop::Open, &s, nx, ny, iy, &mut scratch, &mut open);
        mu_row(sys, Loop::Plus, &s, nx, ny, iy, &mut scratch, &mut plus);
        mu_row(sys, Loop::Minus, &s, nx, ny, iy, &mut scratch, &mut minus);
        if sys.auto_switching() {
            for (h, o) in h.iter_mut().zip(&open) {
                *h = o + sys.c_bar();
            }
        } else {
            h_row(sys, &s, nx, ny, iy, &mut h);
        }
        fold(&mut out, &mut closed, k as u32, [&open, &plus, &minus, &h]);
    }
    out
}

/// Takes one sample's row into the worst so far. A point where a quantity that counts there
/// (μ of the open loop, H, μ of F⁺ on S̄⁺, of F⁻ on S̄⁻) is NaN or infinite for some sample is
/// undefined (NaN in every map), as the conditions check counts it.
fn fold(out: &mut WorstRow, closed: &mut [f64], k: u32, [open, plus, minus, h]: [&[f64]; 4]) {
    for ix in 0..open.len() {
        if out.open[ix].is_nan() {
            continue;
        }
        let (on_plus, on_minus) = (h[ix] >= 0.0, h[ix] <= 0.0);
        let defined = open[ix].is_finite()
            && h[ix].is_finite()
            && (!on_plus || plus[ix].is_finite())
            && (!on_minus || minus[ix].is_finite());
        if !defined {
            out.open[ix] = f64::NAN;
            out.plus[ix] = f64::NAN;
            out.minus[ix] = f64::NAN;
            continue;
        }
        if open[ix] > out.open[ix] {
            out.open[ix] = open[ix];
            out.open_at[ix] = k;
        }
        let mut here = f64::NEG_INFINITY;
        if on_plus {
            out.plus[ix] = out.plus[ix].max(plus[ix]);
            here = plus[ix];
        }
        if on_minus {
            out.minus[ix] = out.minus[ix].max(minus[ix]);
            here = here.max(minus[ix]);
        }
        if here > closed[ix] {
            closed[ix] = here;
            out.closed_at[ix] = k;
        }
    }
}

/// Assembles a projection from its rows (row `iy` at index `iy`).
pub fn assemble(window: &Slice, hidden: Hidden, nx: usize, rows: Vec<WorstRow>) -> Projection {
    let ny = rows.len();
    let grid = |pick: fn(&WorstRow) -> &Vec<f64>| Grid {
        nx,
        ny,
        values: rows.iter().flat_map(|r| pick(r).iter().copied()).collect(),
        slice: window.clone(),
    };
    let (open, plus, minus) = (grid(|r| &r.open), grid(|r| &r.plus), grid(|r| &r.minus));
    let undefined = open.values.iter().filter(|v| v.is_nan()).count();
    Projection {
        slice: window.clone(),
        hidden,
        open,
        plus,
        minus,
        open_at: rows
            .iter()
            .flat_map(|r| r.open_at.iter().copied())
            .collect(),
        closed_at: rows
            .iter()
            .flat_map(|r| r.closed_at.iter().copied())
            .collect(),
        undefined,
    }
}

/// The projection of `window` at `nx`×`ny`, about `budget` states evaluated (all cores).
pub fn project(sys: &System, window: &Slice, nx: usize, ny: usize, budget: usize) -> Projection {
    use rayon::prelude::*;
    let hidden = Hidden::for_window(sys, window, nx * ny, budget);
    let rows = (0..ny)
        .into_par_iter()
        .map(|iy| worst_row(sys, window, &hidden, (nx, ny), iy))
        .collect();
    assemble(window, hidden, nx, rows)
}

impl Projection {
    /// max over the hidden samples of μ of the closed loop at point `i` (F⁺ on S̄⁺, F⁻ on S̄⁻).
    pub fn closed(&self, i: usize) -> f64 {
        let (p, m) = (self.plus.values[i], self.minus.values[i]);
        if p.is_nan() || m.is_nan() {
            f64::NAN
        } else {
            p.max(m)
        }
    }

    /// Which of conditions 1 and 2 some hidden sample breaks at point `i` (μ above −c̄ by
    /// more than the conditions check's tolerance).
    pub fn breaks(&self, i: usize, c_bar: f64) -> [bool; 2] {
        let limit = -c_bar + 1e-9 * c_bar.abs().max(1.0);
        [self.plus.values[i] > limit, self.minus.values[i] > limit]
    }
}
