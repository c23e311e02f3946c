//! The equilibria as the phase portrait draws them: a marker labelled with the type, short
//! segments along the real eigenvectors (coloured as the manifolds they are tangent to),
//! and the hover text with the eigenvalues and eigenvectors; and the separatrices' style.

use egui::Color32;
use egui_plot::{Line, LineStyle, MarkerShape, Points};

use crate::core::analysis::linearization::Linearization;
use crate::jobs::separatrices::Separatrix;
use crate::ui::number_short;

/// The stable manifolds and the eigenvectors of negative eigenvalues.
pub const STABLE_MANIFOLD: Color32 = Color32::from_rgb(0, 150, 175);
/// The unstable manifolds and the eigenvectors of positive eigenvalues.
pub const UNSTABLE_MANIFOLD: Color32 = Color32::from_rgb(215, 80, 0);

/// The name of the equilibria's marker item (the hover looks it up).
pub const ITEM: &str = "equilibria";

/// An equilibrium in the plotted plane with its linearisation there.
pub type Classified = ([f64; 2], Linearization);

/// The eigenvalues to four significant digits: "λ = 2, −1", "λ = −0.5 ± 2i".
pub fn eigenvalue_text(lin: &Linearization) -> String {
    let [(r0, i0), (r1, _)] = lin.eigenvalues;
    let n = |v: f64| number_short(v).replace('-', "−");
    if i0 != 0.0 {
        format!("λ = {} ± {}i", n(r0), n(i0.abs()))
    } else {
        format!("λ = {}, {}", n(r0), n(r1))
    }
}

/// What the hover says of an equilibrium: its type, where it is, its eigenvalues and its
/// real eigenvectors.
pub fn equilibrium_text(p: [f64; 2], lin: &Linearization, names: [&str; 2]) -> String {
    let n = |v: f64| number_short(v).replace('-', "−");
    let mut text = format!(
        "{} at ({} = {}, {} = {}): {}",
        lin.kind.name(),
        names[0],
        n(p[0]),
        names[1],
        n(p[1]),
        eigenvalue_text(lin)
    );
    if !lin.eigenvectors.is_empty() {
        let vs: Vec<String> = lin
            .eigenvectors
            .iter()
            .map(|e| {
                format!(
                    "({}, {}) for {}",
                    n(e.vector[0]),
                    n(e.vector[1]),
                    n(e.value)
                )
            })
            .collect();
        text += &format!("; eigenvectors {}", vs.join(", "));
    }
    text
}

/// The eigenvector segments through each equilibrium, `size` (a fraction of the window
/// `span`, so that they look equally long on any aspect) each way, with the colour of
/// their eigenvalue's sign.
pub fn eigenvector_segments(
    eqs: &[Classified],
    span: [f64; 2],
    size: f64,
) -> Vec<(Color32, [[f64; 2]; 2])> {
    let mut out = Vec::new();
    for (p, lin) in eqs {
        for e in &lin.eigenvectors {
            let [vx, vy] = e.vector;
            let screen = (vx / span[0]).hypot(vy / span[1]);
            if !(screen > 0.0 && screen.is_finite()) {
                continue;
            }
            let t = size / screen;
            let colour = if e.value < 0.0 {
                STABLE_MANIFOLD
            } else if e.value > 0.0 {
                UNSTABLE_MANIFOLD
            } else {
                Color32::from_gray(128)
            };
            out.push((
                colour,
                [
                    [p[0] - t * vx, p[1] - t * vy],
                    [p[0] + t * vx, p[1] + t * vy],
                ],
            ));
        }
    }
    out
}

/// Draws the equilibria: the markers, their type and eigenvalues beside them, the
/// eigenvector segments.
pub fn draw_equilibria(
    pui: &mut egui_plot::PlotUi<'_>,
    eqs: &[Classified],
    ink: Color32,
    span: [f64; 2],
) {
    if eqs.is_empty() {
        return;
    }
    for (colour, seg) in eigenvector_segments(eqs, span, 0.05) {
        pui.line(
            Line::new("eigenvectors", seg.to_vec())
                .color(colour)
                .width(2.5)
                .allow_hover(false),
        );
    }
    let pts: Vec<[f64; 2]> = eqs.iter().map(|(p, _)| *p).collect();
    pui.points(
        Points::new(ITEM, pts)
            .radius(6.0)
            .shape(MarkerShape::Asterisk)
            .color(ink),
    );
    for (p, lin) in eqs {
        pui.text(
            egui_plot::Text::new(
                "",
                egui_plot::PlotPoint::new(p[0], p[1]),
                format!("  {}: {}", lin.kind.name(), eigenvalue_text(lin)),
            )
            .color(ink)
            .anchor(egui::Align2::LEFT_BOTTOM),
        );
    }
}

/// Draws the separatrices: long dashes, the stable manifolds in one colour, the unstable in
/// another (the pairs are solid).
pub fn draw_separatrices<'s>(
    pui: &mut egui_plot::PlotUi<'_>,
    branches: impl Iterator<Item = &'s Separatrix>,
) {
    for b in branches {
        let (name, colour) = if b.stable {
            ("stable manifold", STABLE_MANIFOLD)
        } else {
            ("unstable manifold", UNSTABLE_MANIFOLD)
        };
        pui.line(
            Line::new(name, b.points.clone())
                .color(colour)
                .width(2.0)
                .style(LineStyle::Dashed { length: 12.0 }),
        );
    }
}

/// The equilibrium within 3% of the plot of `at` (relative to the plot's `scale`), the
/// nearest.
pub fn nearest_equilibrium(
    eqs: &[Classified],
    at: [f64; 2],
    scale: [f64; 2],
) -> Option<&Classified> {
    eqs.iter()
        .map(|e| {
            (
                ((e.0[0] - at[0]) / scale[0]).hypot((e.0[1] - at[1]) / scale[1]),
                e,
            )
        })
        .filter(|(d, _)| *d < 0.03)
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, e)| e)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::analysis::linearization::classify;

    #[test]
    fn the_hover_names_the_type_eigenvalues_and_eigenvectors() {
        let saddle = classify([[-1.0, 0.0], [0.0, 2.0]]);
        let t = equilibrium_text([0.5, -0.25], &saddle, ["x1", "x2"]);
        assert_eq!(
            t,
            "saddle at (x1 = 0.5, x2 = −0.25): λ = 2, −1; eigenvectors (0, 1) for 2, (1, 0) for −1"
        );
        let focus = classify([[-0.5, 2.0], [-2.0, -0.5]]);
        assert_eq!(eigenvalue_text(&focus), "λ = −0.5 ± 2i");
        // Four significant digits: 1/3 reads 0.3333, not 0.33 or 0.333333333.
        let node = classify([[-1.0 / 3.0, 0.0], [0.0, -2.0]]);
        assert_eq!(eigenvalue_text(&node), "λ = −0.3333, −2");
    }

    #[test]
    fn eigenvector_segments_run_along_the_eigenvectors_through_the_point() {
        let lin = classify([[-1.0, 1.0], [0.0, -2.0]]);
        let segs = eigenvector_segments(&[([1.0, 2.0], lin)], [4.0, 4.0], 0.05);
        assert_eq!(segs.len(), 2);
        for (colour, [a, b]) in &segs {
            assert_eq!(*colour, STABLE_MANIFOLD);
            // Centred on the point, 0.05 of the window each way.
            assert!(
                ((a[0] + b[0]) / 2.0 - 1.0).abs() < 1e-12
                    && ((a[1] + b[1]) / 2.0 - 2.0).abs() < 1e-12
            );
            assert!(((b[0] - a[0]).hypot(b[1] - a[1]) - 0.4).abs() < 1e-12);
        }
        let r = std::f64::consts::FRAC_1_SQRT_2;
        let [a, b] = segs[1].1;
        assert!(((b[0] - a[0]) / 0.4 - r).abs() < 1e-12 && ((b[1] - a[1]) / 0.4 + r).abs() < 1e-12);
    }
}
