//! The nullclines of the switched closed loop in the plotted plane: the zero sets of its
//! two plotted components, sampled row by row on a grid of at most 160×160 points (the
//! lines need no more than the eye sees) and traced by marching squares. Marching squares
//! also puts a "zero" where a component changes sign by jumping across Σ (F⁺ on one side,
//! F⁻ on the other, neither near 0): near Σ a vertex is kept only where one of the two
//! fields' component is itself within reach of zero.

use super::closed_loop::closed_field;
use super::grid::{Grid, Slice};
use super::regions::sigma_polylines;
use crate::core::model::system::{Field, Loop, System};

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
            let traced = [sigma_polylines(&g(c0)), sigma_polylines(&g(c1))];
            self.lines = Some(continuous_nullclines(
                sys,
                slice,
                &traced,
                cell(slice, nx, ny),
            ));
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

/// How many cells of the component's own slope a kept vertex near Σ may be from a zero.
const REACH: f64 = 2.0;

/// The nullclines of the closed loop's components `ax` (first) and `ay` (second) with the
/// vertices a jump across Σ made removed, each polyline split where they were. `cell` is
/// the grid spacing the lines were traced on.
fn continuous_nullclines(
    sys: &System,
    slice: &Slice,
    lines: &NullclineLines,
    cell: [f64; 2],
) -> NullclineLines {
    let mut ev = sys.evaluator();
    let n = sys.n;
    let (mut fp, mut fm, mut u) = (vec![0.0; n], vec![0.0; n], vec![0.0; sys.m]);
    let (mut jp, mut jm) = (vec![0.0; n * n], vec![0.0; n * n]);
    let (ax, ay) = (slice.ax, slice.ay);
    let mut x = slice.base.clone();
    let mut keep = |c: usize, p: [f64; 2]| -> bool {
        let comp = if c == 0 { ax } else { ay };
        let mut h_at = |q: [f64; 2]| {
            x[ax] = q[0];
            x[ay] = q[1];
            ev.h_value(&x) > 0.0
        };
        // Σ within a cell: the grid edge the vertex lies on may have its ends on two sides.
        let side = h_at(p);
        let near_sigma = [
            [p[0] - cell[0], p[1]],
            [p[0] + cell[0], p[1]],
            [p[0], p[1] - cell[1]],
            [p[0], p[1] + cell[1]],
        ]
        .into_iter()
        .any(|q| h_at(q) != side);
        if !near_sigma {
            return true;
        }
        x[ax] = p[0];
        x[ay] = p[1];
        ev.field(Field::Plus, &x, &mut fp, &mut u);
        ev.field(Field::Minus, &x, &mut fm, &mut u);
        ev.jacobian(Loop::Plus, &x, &mut jp);
        ev.jacobian(Loop::Minus, &x, &mut jm);
        // A field's component has a zero near p when its value is within REACH cells of
        // its own slope (or is 0).
        let near_zero = |f: &[f64], j: &[f64]| {
            let slope = j[comp * n + ax].abs() * cell[0] + j[comp * n + ay].abs() * cell[1];
            let v = f[comp].abs();
            v.is_finite() && (v == 0.0 || v <= REACH * slope)
        };
        near_zero(&fp, &jp) || near_zero(&fm, &jm)
    };
    let mut out: NullclineLines = [Vec::new(), Vec::new()];
    for (c, polylines) in lines.iter().enumerate() {
        for line in polylines {
            let mut run: Vec<[f64; 2]> = Vec::new();
            for &p in line {
                if keep(c, p) {
                    run.push(p);
                } else if !run.is_empty() {
                    let done = std::mem::take(&mut run);
                    if done.len() > 1 {
                        out[c].push(done);
                    }
                }
            }
            if run.len() > 1 {
                out[c].push(run);
            }
        }
    }
    out
}

/// The spacing of an nx × ny grid over `slice`.
fn cell(slice: &Slice, nx: usize, ny: usize) -> [f64; 2] {
    [
        (slice.x[1] - slice.x[0]) / (nx.max(2) - 1) as f64,
        (slice.y[1] - slice.y[0]) / (ny.max(2) - 1) as f64,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::scenario::Scenario;

    /// x1' = x2 − 0.3 − u with u = ±1 switched on H = x1 − 0.1234: x1' jumps from
    /// x2 − 1.3 (S⁺) to x2 + 0.7 (S⁻), changing sign across Σ for −0.7 < x2 < 1.3 without
    /// passing through 0. Its true nullclines are x2 = 1.3 in S⁺ and x2 = −0.7 in S⁻;
    /// x2' = −x2 has the nullcline x2 = 0, continuous across Σ.
    const JUMP: &str = "states = [\"x1\", \"x2\"]\nf = [\"x2 - 0.3\", \"-x2\"]\n\
        g = [[\"-1\"], [\"0\"]]\nu_plus = [\"1\"]\nu_minus = [\"-1\"]\nswitching = \"x1 - 0.1234\"\n\
        [region]\nx1 = [-2.0, 2.0]\nx2 = [-2.0, 2.0]\n";

    /// The lines marching squares traces on an n × n grid, and the nullclines kept.
    fn traced_and_kept(sys: &System, n: usize) -> (NullclineLines, NullclineLines, [f64; 2]) {
        let slice = Slice::from_system(sys);
        let mut job = Nullclines::new(n, n);
        while !job.is_done() {
            job.step(sys, &slice, n);
        }
        let kept = job.into_lines().unwrap();
        let mut raw = [vec![0.0; n * n], vec![0.0; n * n]];
        let mut ev = sys.evaluator();
        let (mut dx, mut u) = (vec![0.0; sys.n], vec![0.0; sys.m]);
        for iy in 0..n {
            for ix in 0..n {
                closed_field(&mut ev, &slice.state_at(ix, iy, n, n), &mut dx, &mut u);
                raw[0][iy * n + ix] = dx[slice.ax];
                raw[1][iy * n + ix] = dx[slice.ay];
            }
        }
        let [c0, c1] = raw;
        let g = |values| Grid {
            nx: n,
            ny: n,
            values,
            slice: slice.clone(),
        };
        let traced = [sigma_polylines(&g(c0)), sigma_polylines(&g(c1))];
        (traced, kept, cell(&slice, n, n))
    }

    #[test]
    fn a_sign_change_by_a_jump_across_sigma_is_no_nullcline() {
        let sys = System::new(&Scenario::from_toml(JUMP).unwrap()).unwrap();
        let (traced, kept, cell) = traced_and_kept(&sys, 96);
        let on_sigma =
            |p: &[f64; 2]| (p[0] - 0.1234).abs() < cell[0] && (-0.5..1.1).contains(&p[1]);
        assert!(
            traced[0].iter().flatten().any(on_sigma),
            "marching squares traces one along Σ"
        );
        assert!(!kept[0].iter().flatten().any(on_sigma), "{:?}", kept[0]);
        // The true ones are kept: x2 = 1.3 right of Σ, x2 = −0.7 left of it.
        let along = |x2: f64, right: bool| {
            kept[0]
                .iter()
                .flatten()
                .filter(|p| (p[1] - x2).abs() < 1e-9 && (p[0] > 0.2) == right)
                .count()
        };
        assert!(
            along(1.3, true) > 20 && along(-0.7, false) > 20,
            "{:?}",
            kept[0]
        );
        // Every vertex left is a zero of the field on its side (or next to Σ).
        for p in kept[0].iter().flatten() {
            let x2 = p[1];
            assert!(
                (x2 - 1.3).abs() < 2.0 * cell[1] || (x2 + 0.7).abs() < 2.0 * cell[1],
                "{p:?}"
            );
        }
        // x2' = −x2 is continuous: its nullcline x2 = 0 is whole, through Σ.
        assert_eq!(kept[1], traced[1]);
    }

    #[test]
    fn a_field_continuous_across_sigma_keeps_every_nullcline_vertex() {
        // Σ is x1 = −0.05 but u± = 0: F⁺ = F⁻, whose nullclines x2 = x1² and x2 = x1 cross Σ.
        let sc = Scenario::from_toml(
            "states = [\"x1\", \"x2\"]\nf = [\"x2 - x1^2\", \"x1 - x2\"]\n\
             switching = \"x1 + 0.05\"\n[region]\nx1 = [-1.5, 1.5]\nx2 = [-1.0, 2.0]\n",
        )
        .unwrap();
        let sys = System::new(&sc).unwrap();
        let (traced, kept, _) = traced_and_kept(&sys, 64);
        for c in 0..2 {
            assert!(!traced[c].is_empty());
            assert_eq!(kept[c], traced[c], "{c}");
        }
    }
}
