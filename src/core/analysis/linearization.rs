//! The linearisation of the closed loop at an equilibrium in the plotted plane: its type
//! (saddle, node, focus, centre, degenerate), its eigenvalues and its real eigenvectors.
//!
//! The matrix is the 2×2 block of the Jacobian on the plotted axes (∂F⁺/∂x where H > 0,
//! ∂F⁻/∂x elsewhere, as the equilibria are found); for n > 2 the type is the one within the
//! slice. A "centre" is the linearisation's: the nonlinear flow may still spiral slowly.

use crate::core::model::system::{Evaluator, Loop, System};

/// What the flow does near an equilibrium, by the eigenvalues of its linearisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EquilibriumKind {
    /// Real eigenvalues of opposite signs.
    Saddle,
    /// Real eigenvalues, both negative.
    StableNode,
    /// Real eigenvalues, both positive.
    UnstableNode,
    /// Complex eigenvalues with a negative real part.
    StableFocus,
    /// Complex eigenvalues with a positive real part.
    UnstableFocus,
    /// Purely imaginary eigenvalues.
    Centre,
    /// An eigenvalue zero (to rounding): the linearisation does not decide.
    Degenerate,
}

impl EquilibriumKind {
    /// The type as a person reads it ("stable focus").
    pub fn name(self) -> &'static str {
        match self {
            Self::Saddle => "saddle",
            Self::StableNode => "stable node",
            Self::UnstableNode => "unstable node",
            Self::StableFocus => "stable focus",
            Self::UnstableFocus => "unstable focus",
            Self::Centre => "centre",
            Self::Degenerate => "degenerate",
        }
    }
}

/// A real eigenvalue with a unit eigenvector in the plotted plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eigenvector {
    /// λ.
    pub value: f64,
    /// v with |v| = 1 and A v = λ v; its sign is chosen so that its first non-zero
    /// component is positive.
    pub vector: [f64; 2],
}

/// The linearisation at a point.
#[derive(Debug, Clone, PartialEq)]
pub struct Linearization {
    /// The 2×2 matrix, rows [[a, b], [c, d]].
    pub jacobian: [[f64; 2]; 2],
    /// The type.
    pub kind: EquilibriumKind,
    /// The eigenvalues (re, im): the larger real one first, or the pair re ± i·im (im > 0
    /// first).
    pub eigenvalues: [(f64, f64); 2],
    /// The real eigenvectors: two for distinct real eigenvalues (and for a multiple of the
    /// identity, e1 and e2), one for a defective double eigenvalue, none for complex ones.
    pub eigenvectors: Vec<Eigenvector>,
}

impl Linearization {
    /// The eigenvector of the positive eigenvalue and the one of the negative eigenvalue,
    /// for a saddle.
    pub fn saddle_directions(&self) -> Option<(Eigenvector, Eigenvector)> {
        if self.kind != EquilibriumKind::Saddle {
            return None;
        }
        let unstable = self.eigenvectors.iter().find(|e| e.value > 0.0)?;
        let stable = self.eigenvectors.iter().find(|e| e.value < 0.0)?;
        Some((*unstable, *stable))
    }
}

/// Relative size below which a determinant, trace or discriminant counts as zero: a few
/// hundred roundings of the entries.
const ZERO: f64 = 1e-12;

/// Classifies a 2×2 matrix [[a, b], [c, d]].
pub fn classify(jacobian: [[f64; 2]; 2]) -> Linearization {
    let [[a, b], [c, d]] = jacobian;
    let scale = a.abs().max(b.abs()).max(c.abs()).max(d.abs());
    let tr = a + d;
    let det = a * d - b * c;
    // tr²/4 − det without the cancellation when the eigenvalues are close.
    let disc = 0.25 * (a - d) * (a - d) + b * c;
    let finite = [a, b, c, d].iter().all(|v| v.is_finite());
    let (tol1, tol2) = (ZERO * scale, ZERO * scale * scale);
    let eigenvalues = if disc >= -tol2 {
        let root = disc.max(0.0).sqrt();
        let big = 0.5 * tr + if tr >= 0.0 { root } else { -root };
        // The smaller by det/λ (no cancellation); both from the trace when det/λ is 0/0.
        let small = if big != 0.0 {
            det / big
        } else {
            0.5 * tr - root
        };
        let (hi, lo) = if big >= small {
            (big, small)
        } else {
            (small, big)
        };
        [(hi, 0.0), (lo, 0.0)]
    } else {
        let im = (-disc).sqrt();
        [(0.5 * tr, im), (0.5 * tr, -im)]
    };
    let kind = if !finite || scale == 0.0 || det.abs() <= tol2 {
        EquilibriumKind::Degenerate
    } else if det < 0.0 {
        EquilibriumKind::Saddle
    } else if disc < -tol2 {
        if tr.abs() <= tol1 {
            EquilibriumKind::Centre
        } else if tr < 0.0 {
            EquilibriumKind::StableFocus
        } else {
            EquilibriumKind::UnstableFocus
        }
    } else if tr < 0.0 {
        EquilibriumKind::StableNode
    } else {
        EquilibriumKind::UnstableNode
    };
    let eigenvectors = if !finite || eigenvalues[0].1 != 0.0 {
        Vec::new()
    } else {
        real_eigenvectors(jacobian, [eigenvalues[0].0, eigenvalues[1].0], tol1)
    };
    Linearization {
        jacobian,
        kind,
        eigenvalues,
        eigenvectors,
    }
}

/// Unit eigenvectors for the real eigenvalues `[hi, lo]`.
fn real_eigenvectors(
    [[a, b], [c, d]]: [[f64; 2]; 2],
    values: [f64; 2],
    tol: f64,
) -> Vec<Eigenvector> {
    let double = (values[0] - values[1]).abs() <= tol.max(f64::EPSILON * values[0].abs());
    if double {
        // A − λI has rank 0 (every vector: e1 and e2) or rank 1 (one direction).
        let lambda = 0.5 * (values[0] + values[1]);
        return match null_vector([[a - lambda, b], [c, d - lambda]], tol) {
            Some(v) => vec![Eigenvector {
                value: lambda,
                vector: v,
            }],
            None => vec![
                Eigenvector {
                    value: lambda,
                    vector: [1.0, 0.0],
                },
                Eigenvector {
                    value: lambda,
                    vector: [0.0, 1.0],
                },
            ],
        };
    }
    values
        .iter()
        .filter_map(|&lambda| {
            null_vector([[a - lambda, b], [c, d - lambda]], tol).map(|vector| Eigenvector {
                value: lambda,
                vector,
            })
        })
        .collect()
}

/// A unit vector v with M v ≈ 0 for a singular M, from the row of M with the larger norm
/// (v ⟂ that row); None when M is zero to `tol`.
fn null_vector([[p, q], [r, s]]: [[f64; 2]; 2], tol: f64) -> Option<[f64; 2]> {
    let (u, w) = if p.hypot(q) >= r.hypot(s) {
        (p, q)
    } else {
        (r, s)
    };
    let len = u.hypot(w);
    if len.is_nan() || len <= tol {
        return None;
    }
    let mut v = [w / len, -u / len];
    if v[0] < 0.0 || (v[0] == 0.0 && v[1] < 0.0) {
        v = [-v[0], -v[1]];
    }
    Some([v[0] + 0.0, v[1] + 0.0])
}

/// The 2×2 block on the plotted axes of the closed loop's Jacobian at x: ∂F⁺/∂x where
/// H(x) > 0, ∂F⁻/∂x elsewhere.
pub fn plane_jacobian(
    ev: &mut Evaluator<'_>,
    x: &[f64],
    (ax, ay): (usize, usize),
) -> [[f64; 2]; 2] {
    let n = x.len();
    let mut j = vec![0.0; n * n];
    let l = if ev.h_value(x) > 0.0 {
        Loop::Plus
    } else {
        Loop::Minus
    };
    ev.jacobian(l, x, &mut j);
    [
        [j[ax * n + ax], j[ax * n + ay]],
        [j[ay * n + ax], j[ay * n + ay]],
    ]
}

/// The closed loop linearised at x (a full state) on the plotted axes.
pub fn linearize(sys: &System, x: &[f64], axes: (usize, usize)) -> Linearization {
    classify(plane_jacobian(&mut sys.evaluator(), x, axes))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 2], b: [f64; 2]) -> bool {
        (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12
    }

    #[test]
    fn diag_minus_one_two_is_a_saddle_along_the_axes() {
        let l = classify([[-1.0, 0.0], [0.0, 2.0]]);
        assert_eq!(l.kind, EquilibriumKind::Saddle);
        assert_eq!(l.eigenvalues, [(2.0, 0.0), (-1.0, 0.0)]);
        let (u, s) = l.saddle_directions().unwrap();
        assert_eq!((u.value, s.value), (2.0, -1.0));
        assert!(close(u.vector, [0.0, 1.0]), "{u:?}");
        assert!(close(s.vector, [1.0, 0.0]), "{s:?}");
    }

    #[test]
    fn a_rotation_is_a_centre_with_no_real_eigenvectors() {
        let l = classify([[0.0, 1.0], [-1.0, 0.0]]);
        assert_eq!(l.kind, EquilibriumKind::Centre);
        assert_eq!(l.eigenvalues, [(0.0, 1.0), (0.0, -1.0)]);
        assert!(l.eigenvectors.is_empty());
    }

    #[test]
    fn an_upper_triangular_matrix_is_a_stable_node_with_its_two_eigenvectors() {
        let l = classify([[-1.0, 1.0], [0.0, -2.0]]);
        assert_eq!(l.kind, EquilibriumKind::StableNode);
        assert_eq!(l.eigenvalues, [(-1.0, 0.0), (-2.0, 0.0)]);
        let r = std::f64::consts::FRAC_1_SQRT_2;
        assert!(close(l.eigenvectors[0].vector, [1.0, 0.0]), "{l:?}");
        assert!(close(l.eigenvectors[1].vector, [r, -r]), "{l:?}");
    }

    #[test]
    fn foci_unstable_nodes_and_degenerate_points_by_their_closed_forms() {
        // λ = −0.5 ± 2i and 0.5 ± 2i.
        let f = classify([[-0.5, 2.0], [-2.0, -0.5]]);
        assert_eq!(f.kind, EquilibriumKind::StableFocus);
        assert_eq!(f.eigenvalues, [(-0.5, 2.0), (-0.5, -2.0)]);
        assert_eq!(
            classify([[0.5, 2.0], [-2.0, 0.5]]).kind,
            EquilibriumKind::UnstableFocus
        );
        let n = classify([[3.0, 0.0], [1.0, 1.0]]);
        assert_eq!(n.kind, EquilibriumKind::UnstableNode);
        assert_eq!(n.eigenvalues, [(3.0, 0.0), (1.0, 0.0)]);
        // (A − 3I) v = 0: v = (2, 1)/√5; (A − I) v = 0: v = e2.
        let s5 = 5f64.sqrt();
        assert!(
            close(n.eigenvectors[0].vector, [2.0 / s5, 1.0 / s5]),
            "{n:?}"
        );
        assert!(close(n.eigenvectors[1].vector, [0.0, 1.0]), "{n:?}");
        // A zero eigenvalue.
        let d = classify([[1.0, 2.0], [2.0, 4.0]]);
        assert_eq!(d.kind, EquilibriumKind::Degenerate);
        assert_eq!(d.eigenvalues[0].0, 5.0);
        assert!(d.eigenvalues[1].0.abs() < 1e-15);
        assert_eq!(classify([[0.0; 2]; 2]).kind, EquilibriumKind::Degenerate);
        assert_eq!(
            classify([[f64::NAN, 0.0], [0.0, 1.0]]).kind,
            EquilibriumKind::Degenerate
        );
    }

    #[test]
    fn double_eigenvalues_give_one_or_two_eigenvectors() {
        // −I: every direction; a Jordan block: one.
        let star = classify([[-1.0, 0.0], [0.0, -1.0]]);
        assert_eq!(star.kind, EquilibriumKind::StableNode);
        assert_eq!(star.eigenvectors.len(), 2);
        let jordan = classify([[-1.0, 1.0], [0.0, -1.0]]);
        assert_eq!(jordan.kind, EquilibriumKind::StableNode);
        assert_eq!(jordan.eigenvectors.len(), 1);
        assert!(close(jordan.eigenvectors[0].vector, [1.0, 0.0]));
    }

    #[test]
    fn eigenvectors_satisfy_a_v_equals_lambda_v_on_a_general_saddle() {
        let a = [[0.3, -1.7], [-2.2, 0.9]];
        let l = classify(a);
        assert_eq!(l.kind, EquilibriumKind::Saddle);
        assert_eq!(l.eigenvectors.len(), 2);
        let tr = 1.2;
        let det = 0.27 - 3.74;
        assert!((l.eigenvalues[0].0 + l.eigenvalues[1].0 - tr).abs() < 1e-12);
        assert!((l.eigenvalues[0].0 * l.eigenvalues[1].0 - det).abs() < 1e-12);
        for e in &l.eigenvectors {
            let [x, y] = e.vector;
            assert!((x.hypot(y) - 1.0).abs() < 1e-14);
            let r0 = a[0][0] * x + a[0][1] * y - e.value * x;
            let r1 = a[1][0] * x + a[1][1] * y - e.value * y;
            assert!(r0.hypot(r1) < 1e-12, "{e:?}");
        }
    }

    #[test]
    fn the_jacobian_of_a_system_is_taken_on_the_plotted_axes() {
        let sc = crate::core::model::scenario::Scenario::from_toml(
            "states = [\"a\", \"b\", \"c\"]\nf = [\"-a + 5*c\", \"7*b\", \"2*a - 3*b\"]\n",
        )
        .unwrap();
        let sys = System::new(&sc).unwrap();
        // The (a, c) block of [[−1, 0, 5], [0, 7, 0], [2, −3, 0]].
        let l = linearize(&sys, &[0.0, 0.0, 0.0], (0, 2));
        assert_eq!(l.jacobian, [[-1.0, 5.0], [2.0, 0.0]]);
        assert_eq!(l.kind, EquilibriumKind::Saddle);
    }
}
