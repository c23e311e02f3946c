//! The nullclines of the switched closed loop in the plotted plane: the zero sets of its
//! two plotted components, sampled row by row on a grid of at most 160×160 points (the
//! lines need no more than the eye sees) and traced by marching squares.

use super::closed_loop::closed_field;
use super::grid::{Grid, Slice};
use super::sigma::sigma_polylines;
use crate::core::model::system::System;

/// Polylines of each of the two plotted components' zero set.
pub type NullclineLines = [Vec<Vec<[f64; 2]>>; 2];

/// The nullclines' grid of the two plotted closed-loop components, sampled a few rows at
/// a time, then traced.
pub struct Nullclines {
    nx: usize,
    ny: usize,
    row: usize,
    comp: [Vec<f64>; 2],
    lines: Option<NullclineLines>,
}

impl Nullclines {
    /// For a map of nx×ny points (the trace uses at most 160 per axis).
    pub fn new(nx: usize, ny: usize) -> Self {
        let (nx, ny) = (nx.min(160), ny.min(160));
        Self {
            nx,
            ny,
            row: 0,
            comp: [vec![0.0; nx * ny], vec![0.0; nx * ny]],
            lines: None,
        }
    }

    /// Whether the lines are traced.
    pub fn is_done(&self) -> bool {
        self.lines.is_some()
    }

    /// The traced lines (None until [`is_done`](Self::is_done)).
    pub fn into_lines(self) -> Option<NullclineLines> {
        self.lines
    }

    /// Samples up to `rows` rows, or traces the lines once all are sampled.
    pub fn step(&mut self, sys: &System, slice: &Slice, rows: usize) {
        let (nx, ny) = (self.nx, self.ny);
        if self.row >= ny {
            let [c0, c1] = std::mem::take(&mut self.comp);
            let g = |values| Grid {
                nx,
                ny,
                values,
                slice: slice.clone(),
            };
            self.lines = Some([sigma_polylines(&g(c0)), sigma_polylines(&g(c1))]);
            return;
        }
        let mut ev = sys.evaluator();
        let n = sys.n;
        let (mut dx, mut u) = (vec![0.0; n], vec![0.0; sys.m]);
        let end = self.row.saturating_add(rows).min(ny);
        for iy in self.row..end {
            for ix in 0..nx {
                let x = slice.state_at(ix, iy, nx, ny);
                closed_field(&mut ev, &x, &mut dx, &mut u);
                self.comp[0][iy * nx + ix] = dx[slice.ax];
                self.comp[1][iy * nx + ix] = dx[slice.ay];
            }
        }
        self.row = end;
    }
}
