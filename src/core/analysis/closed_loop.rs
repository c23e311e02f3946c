//! The switched closed loop in the plotted plane: its field at a point (F⁺ where H > 0,
//! F⁻ elsewhere) and the plotted 2×2 block of its Jacobian, for the nullclines, the
//! equilibria and the phase portrait's arrows.

use crate::core::model::system::{Evaluator, Field, Loop};

/// The closed-loop field at x (F+ where H > 0, F- elsewhere).
pub fn closed_field(ev: &mut Evaluator<'_>, x: &[f64], dx: &mut [f64], u: &mut [f64]) {
    let h = ev.h_value(x);
    ev.field(if h > 0.0 { Field::Plus } else { Field::Minus }, x, dx, u);
}

/// The plotted 2×2 block (a b; c d) of the closed loop's Jacobian at x (∂F⁺/∂x where
/// H > 0, ∂F⁻/∂x otherwise); `j` is n×n scratch.
pub fn plane_jacobian(
    ev: &mut Evaluator<'_>,
    x: &[f64],
    (ax, ay): (usize, usize),
    j: &mut [f64],
) -> (f64, f64, f64, f64) {
    let n = x.len();
    let h = ev.h_value(x);
    ev.jacobian(if h > 0.0 { Loop::Plus } else { Loop::Minus }, x, j);
    (
        j[ax * n + ax],
        j[ax * n + ay],
        j[ay * n + ax],
        j[ay * n + ay],
    )
}
