//! Equilibria of the switched closed loop in the plotted plane: Newton on the plotted
//! components from a grid of seeds, with the eigenvalues of the plotted Jacobian block.

use super::closed_loop::{closed_field, plane_jacobian};
use super::grid::Slice;
use crate::core::model::system::System;

/// An equilibrium in the plotted plane with the eigenvalues (re, im) of its Jacobian.
pub type Equilibrium = ([f64; 2], Vec<(f64, f64)>);

/// Equilibria of the closed loop in the plotted plane, by Newton from a grid of seeds.
pub fn equilibria(sys: &System, slice: &Slice) -> Vec<Equilibrium> {
    let n = sys.n;
    let mut ev = sys.evaluator();
    let (mut dx, mut u) = (vec![0.0; n], vec![0.0; sys.m]);
    let mut j = vec![0.0; n * n];
    let mut found: Vec<Equilibrium> = Vec::new();
    let (ax, ay) = (slice.ax, slice.ay);
    let span = ((slice.x[1] - slice.x[0]).powi(2) + (slice.y[1] - slice.y[0]).powi(2)).sqrt();
    for sy in 0..8 {
        for sx in 0..8 {
            let mut x = slice.state_at(sx, sy, 8, 8);
            let mut ok = false;
            for _ in 0..40 {
                closed_field(&mut ev, &x, &mut dx, &mut u);
                let (a, b, c, d) = plane_jacobian(&mut ev, &x, (ax, ay), &mut j);
                let det = a * d - b * c;
                if !det.is_finite() || det.abs() < 1e-14 {
                    break;
                }
                let (f0, f1) = (dx[ax], dx[ay]);
                let s0 = (d * f0 - b * f1) / det;
                let s1 = (-c * f0 + a * f1) / det;
                x[ax] -= s0;
                x[ay] -= s1;
                if !(x[ax].is_finite() && x[ay].is_finite()) {
                    break;
                }
                if s0.hypot(s1) < 1e-12 * span.max(1.0) {
                    closed_field(&mut ev, &x, &mut dx, &mut u);
                    ok = dx[ax].hypot(dx[ay]) < 1e-8;
                    break;
                }
            }
            let inside = x[ax] >= slice.x[0]
                && x[ax] <= slice.x[1]
                && x[ay] >= slice.y[0]
                && x[ay] <= slice.y[1];
            if ok
                && inside
                && !found
                    .iter()
                    .any(|(p, _)| (p[0] - x[ax]).hypot(p[1] - x[ay]) < 1e-6 * span.max(1.0))
            {
                let (a, b, c, d) = plane_jacobian(&mut ev, &x, (ax, ay), &mut j);
                let tr = a + d;
                let det = a * d - b * c;
                let disc = tr * tr / 4.0 - det;
                let eig = if disc >= 0.0 {
                    vec![(tr / 2.0 + disc.sqrt(), 0.0), (tr / 2.0 - disc.sqrt(), 0.0)]
                } else {
                    vec![(tr / 2.0, (-disc).sqrt()), (tr / 2.0, -(-disc).sqrt())]
                };
                found.push(([x[ax], x[ay]], eig));
            }
            if found.len() >= 12 {
                return found;
            }
        }
    }
    found
}
