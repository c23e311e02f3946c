//! The nullclines as drawn: the analysis traces the zero sets of the closed loop's two
//! plotted components by marching squares, which also puts a "zero" where a component
//! changes sign by jumping across Σ (F⁺ on one side, F⁻ on the other, neither near 0).
//! Those vertices are dropped here: near Σ a vertex is kept only where one of the two
//! fields' component is itself within reach of zero.

use super::Polyline;
use crate::core::analysis::Slice;
use crate::core::model::system::{Field, Loop, System};

/// The largest grid the analysis traces the nullclines on, per axis (`compute`'s
/// nullcline grid: the μ map's resolution, at most this).
pub const NULLCLINE_GRID_MAX: usize = 160;

/// How many cells of the component's own slope a kept vertex near Σ may be from a zero.
const REACH: f64 = 2.0;

/// The nullclines of the closed loop's components `ax` (first) and `ay` (second) with the
/// vertices a jump across Σ made removed, each polyline split where they were. `cell` is
/// the grid spacing the lines were traced on.
pub fn continuous_nullclines(
    sys: &System,
    slice: &Slice,
    lines: &[Vec<Polyline>; 2],
    cell: [f64; 2],
) -> [Vec<Polyline>; 2] {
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
    let mut out: [Vec<Polyline>; 2] = [Vec::new(), Vec::new()];
    for (c, polylines) in lines.iter().enumerate() {
        for line in polylines {
            let mut run: Polyline = Vec::new();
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

/// The spacing of the nullclines' grid for an analysis at nx × ny over `slice`.
pub fn nullcline_cell(slice: &Slice, nx: usize, ny: usize) -> [f64; 2] {
    let cells = |n: usize| (n.clamp(2, NULLCLINE_GRID_MAX) - 1) as f64;
    [
        (slice.x[1] - slice.x[0]) / cells(nx),
        (slice.y[1] - slice.y[0]) / cells(ny),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::scenario::Scenario;
    use std::sync::Arc;

    /// x1' = x2 − 0.3 − u with u = ±1 switched on H = x1 − 0.1234: x1' jumps from
    /// x2 − 1.3 (S⁺) to x2 + 0.7 (S⁻), changing sign across Σ for −0.7 < x2 < 1.3 without
    /// passing through 0. Its true nullclines are x2 = 1.3 in S⁺ and x2 = −0.7 in S⁻;
    /// x2' = −x2 has the nullcline x2 = 0, continuous across Σ.
    pub(crate) const JUMP: &str = "states = [\"x1\", \"x2\"]\nf = [\"x2 - 0.3\", \"-x2\"]\n\
        g = [[\"-1\"], [\"0\"]]\nu_plus = [\"1\"]\nu_minus = [\"-1\"]\nswitching = \"x1 - 0.1234\"\n\
        [region]\nx1 = [-2.0, 2.0]\nx2 = [-2.0, 2.0]\n";

    #[test]
    fn a_sign_change_by_a_jump_across_sigma_is_no_nullcline() {
        let sys = Arc::new(System::new(&Scenario::from_toml(JUMP).unwrap()).unwrap());
        let an = super::super::testing::analysed(&sys, 96);
        let cell = nullcline_cell(&an.slice, an.mu_open.nx, an.mu_open.ny);
        // The analysis traces one along Σ (the bug this filter is for).
        let on_sigma =
            |p: &[f64; 2]| (p[0] - 0.1234).abs() < cell[0] && (-0.5..1.1).contains(&p[1]);
        assert!(
            an.nullclines[0].iter().flatten().any(on_sigma),
            "the traced lines have Σ"
        );
        let drawn = continuous_nullclines(&sys, &an.slice, &an.nullclines, cell);
        assert!(!drawn[0].iter().flatten().any(on_sigma), "{:?}", drawn[0]);
        // The true ones are kept: x2 = 1.3 right of Σ, x2 = −0.7 left of it.
        let along = |x2: f64, right: bool| {
            drawn[0]
                .iter()
                .flatten()
                .filter(|p| (p[1] - x2).abs() < 1e-9 && (p[0] > 0.2) == right)
                .count()
        };
        assert!(
            along(1.3, true) > 20 && along(-0.7, false) > 20,
            "{:?}",
            drawn[0]
        );
        // Every vertex left is a zero of the field on its side (or next to Σ).
        for p in drawn[0].iter().flatten() {
            let x2 = p[1];
            assert!(
                (x2 - 1.3).abs() < 2.0 * cell[1] || (x2 + 0.7).abs() < 2.0 * cell[1],
                "{p:?}"
            );
        }
        // x2' = −x2 is continuous: its nullcline x2 = 0 is whole, through Σ.
        let before: usize = an.nullclines[1].iter().map(Vec::len).sum();
        let after: usize = drawn[1].iter().map(Vec::len).sum();
        assert_eq!(before, after);
        assert_eq!(drawn[1].len(), an.nullclines[1].len());
    }

    #[test]
    fn a_field_continuous_across_sigma_keeps_every_nullcline_vertex() {
        // Σ is x1 = −0.05 but u± = 0: F⁺ = F⁻, whose nullclines x2 = x1² and x2 = x1 cross Σ.
        let sc = Scenario::from_toml(
            "states = [\"x1\", \"x2\"]\nf = [\"x2 - x1^2\", \"x1 - x2\"]\n\
             switching = \"x1 + 0.05\"\n[region]\nx1 = [-1.5, 1.5]\nx2 = [-1.0, 2.0]\n",
        )
        .unwrap();
        let sys = Arc::new(System::new(&sc).unwrap());
        let an = super::super::testing::analysed(&sys, 64);
        let cell = nullcline_cell(&an.slice, an.mu_open.nx, an.mu_open.ny);
        let drawn = continuous_nullclines(&sys, &an.slice, &an.nullclines, cell);
        assert!(!an.sigma.is_empty());
        for c in 0..2 {
            assert!(!an.nullclines[c].is_empty());
            assert_eq!(drawn[c], an.nullclines[c], "{c}");
        }
    }
}
