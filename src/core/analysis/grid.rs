//! The 2-D slice of state space and maps over it: μ of the open or closed loop and H,
//! row by row (rayon natively, one thread on wasm).

use crate::core::expr::BATCH;
use crate::core::model::measure::{NormKind, mu_plain};
use crate::core::model::system::{Loop, System};
use rayon::prelude::*;

/// A 2-D slice of state space: two plotted states, the rest fixed.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Slice {
    /// State index on the horizontal axis.
    pub ax: usize,
    /// State index on the vertical axis.
    pub ay: usize,
    /// A full state vector; entries `ax` and `ay` are overwritten per point.
    pub base: Vec<f64>,
    /// Horizontal range.
    pub x: [f64; 2],
    /// Vertical range.
    pub y: [f64; 2],
}

impl Slice {
    /// The scenario's default view: its `[view]` axes over its `[region]` box.
    pub fn from_system(sys: &System) -> Self {
        let sc = &sys.scenario;
        let (ax, ay) = sc.view_axes();
        let base = (0..sys.n).map(|i| sc.fixed_value(i)).collect();
        Self {
            ax,
            ay,
            base,
            x: sc.range(ax),
            y: sc.range(ay.min(sys.n - 1)),
        }
    }

    /// The state at grid point (ix, iy) of an nx×ny grid.
    pub fn state_at(&self, ix: usize, iy: usize, nx: usize, ny: usize) -> Vec<f64> {
        let mut s = self.base.clone();
        s[self.ax] = lerp(self.x, ix, nx);
        if self.ay != self.ax {
            s[self.ay] = lerp(self.y, iy, ny);
        }
        s
    }
}

/// `lo + i (hi − lo)/(n − 1)`, the grid convention of the `map` command.
#[inline]
pub fn lerp(r: [f64; 2], i: usize, n: usize) -> f64 {
    if n <= 1 {
        return 0.5 * (r[0] + r[1]);
    }
    r[0] + i as f64 * (r[1] - r[0]) / (n - 1) as f64
}

/// A scalar field sampled on a grid, `values[iy * nx + ix]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Columns.
    pub nx: usize,
    /// Rows.
    pub ny: usize,
    /// Row-major values, y outer.
    pub values: Vec<f64>,
    /// The slice it was computed on.
    pub slice: Slice,
}

impl Grid {
    /// Minimum and maximum over the finite values (None if none is finite).
    pub fn finite_range(&self) -> Option<(f64, f64)> {
        let mut it = self.values.iter().copied().filter(|v| v.is_finite());
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), v| (lo.min(v), hi.max(v))))
    }
}

/// μ of the Jacobian of a loop over the slice, on an nx×ny grid, using all cores.
pub fn mu_map(sys: &System, l: Loop, slice: &Slice, nx: usize, ny: usize) -> Grid {
    let mut values = vec![0.0; nx * ny];
    values.par_chunks_mut(nx.max(1)).enumerate().for_each_init(
        || sys.jacobian_program(l).scratch(),
        |scratch, (iy, row)| mu_row(sys, l, slice, nx, ny, iy, scratch, row),
    );
    Grid {
        nx,
        ny,
        values,
        slice: slice.clone(),
    }
}

/// Computes one row of [`mu_map`] (exposed for `AnalysisJob`, which computes rows in slices).
#[allow(clippy::too_many_arguments)]
pub fn mu_row(
    sys: &System,
    l: Loop,
    slice: &Slice,
    nx: usize,
    ny: usize,
    iy: usize,
    scratch: &mut crate::core::expr::Scratch,
    row: &mut [f64],
) {
    let prog = sys.jacobian_program(l);
    let n = sys.n;
    for (k, &b) in slice.base.iter().enumerate() {
        prog.fill_input(scratch, k, b);
    }
    if slice.ay != slice.ax {
        prog.fill_input(scratch, slice.ay, lerp(slice.y, iy, ny));
    }
    // What depends on the row's fixed inputs alone is computed once per row.
    prog.run_invariant(scratch, slice.ax);
    let mut xs = [0.0f64; BATCH];
    let mut start = 0;
    let plain2 = n == 2 && !sys.norm.is_weighted();
    let mut a = vec![0.0; n * n];
    while start < nx {
        let len = (nx - start).min(BATCH);
        for (i, x) in xs.iter_mut().enumerate().take(len) {
            *x = lerp(slice.x, start + i, nx);
        }
        prog.set_input(scratch, slice.ax, &xs[..len]);
        prog.run_varying(scratch, len);
        let out = &mut row[start..start + len];
        if plain2 {
            let (j11, j12, j21, j22) = (
                prog.output(scratch, 0),
                prog.output(scratch, 1),
                prog.output(scratch, 2),
                prog.output(scratch, 3),
            );
            match sys.norm.kind {
                NormKind::One => {
                    for i in 0..len {
                        out[i] = max_nan(j11[i] + j21[i].abs(), j22[i] + j12[i].abs());
                    }
                }
                NormKind::Inf => {
                    for i in 0..len {
                        out[i] = max_nan(j11[i] + j12[i].abs(), j22[i] + j21[i].abs());
                    }
                }
                NormKind::Two => {
                    for i in 0..len {
                        let m = 0.5 * (j11[i] + j22[i]);
                        let d = 0.5 * (j11[i] - j22[i]);
                        let o = 0.5 * (j12[i] + j21[i]);
                        out[i] = m + (d * d + o * o).sqrt();
                    }
                }
            }
        } else {
            for (i, o) in out.iter_mut().enumerate() {
                for (e, ae) in a.iter_mut().enumerate() {
                    *ae = prog.output(scratch, e)[i];
                }
                *o = if sys.norm.is_weighted() {
                    sys.norm.mu(&a, n)
                } else {
                    mu_plain(sys.norm.kind, &a, n)
                };
            }
        }
        start += len;
    }
}

#[inline]
fn max_nan(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// H over the slice (μ of the open loop plus c̄ when automatic, the typed H otherwise).
pub fn h_map(sys: &System, slice: &Slice, nx: usize, ny: usize) -> Grid {
    if sys.auto_switching() {
        let mut g = mu_map(sys, Loop::Open, slice, nx, ny);
        for v in &mut g.values {
            *v += sys.c_bar();
        }
        return g;
    }
    let mut values = vec![0.0; nx * ny];
    values
        .par_chunks_mut(nx.max(1))
        .enumerate()
        .for_each(|(iy, row)| h_row(sys, slice, nx, ny, iy, row));
    Grid {
        nx,
        ny,
        values,
        slice: slice.clone(),
    }
}

/// H on the grid of `mu_open` (μ + c_bar when automatic, the typed H otherwise).
pub fn h_grid(sys: &System, mu_open: Grid) -> Grid {
    if sys.auto_switching() {
        let mut g = mu_open;
        for v in &mut g.values {
            *v += sys.c_bar();
        }
        g
    } else {
        h_map(sys, &mu_open.slice, mu_open.nx, mu_open.ny)
    }
}

/// One row of a typed H over the slice (the automatic H is μ + c̄: see [`h_map`]).
pub fn h_row(sys: &System, slice: &Slice, nx: usize, ny: usize, iy: usize, row: &mut [f64]) {
    let mut ev = sys.evaluator();
    for (ix, v) in row.iter_mut().enumerate() {
        *v = ev.h_value(&slice.state_at(ix, iy, nx, ny));
    }
}
